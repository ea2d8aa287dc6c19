"""The random stream of the shaking kernels: SplitMix64 on a state array (1,) uint64.

A kernel and its reference (:mod:`bridges._reference.shaking`) draw the same stream, and a run
depends only on the seed the wrapper derives from the user's.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# SplitMix64 (Steele, Lea & Flood 2014): small, fast, and trivially mirrored in Python.
GOLDEN = np.uint64(0x9E3779B97F4A7C15)
MIX1 = np.uint64(0xBF58476D1CE4E5B9)
MIX2 = np.uint64(0x94D049BB133111EB)
_S11, _S27, _S30, _S31 = np.uint64(11), np.uint64(27), np.uint64(30), np.uint64(31)
TO_UNIT = 1.0 / 9007199254740992.0  # 2**-53


@njit(cache=True)
def next_u64(state):
    s = state[0] + GOLDEN
    state[0] = s
    z = (s ^ (s >> _S30)) * MIX1
    z = (z ^ (z >> _S27)) * MIX2
    return z ^ (z >> _S31)


@njit(cache=True)
def uniform(state):
    """Uniform double in [0, 1) from the top 53 bits."""
    # Through int64, which holds 53 bits exactly: a cheaper conversion than from uint64.
    return float(np.int64(next_u64(state) >> _S11)) * TO_UNIT


@njit(cache=True)
def shuffle(items, m, state):
    """Fisher-Yates shuffle of items[:m] in place."""
    for k in range(m - 1, 0, -1):
        j = int(uniform(state) * (k + 1))
        items[k], items[j] = items[j], items[k]
