"""Grey-level morphological reconstruction by dilation: the numba kernel.

Its reference is :func:`bridges._reference.imaging.reconstruction` (scikit-image's, which
sorts every voxel and is the slowest step of the default noise removal).

Private module. Inputs are C-contiguous float32 arrays of one 3-D shape, validated by the
caller: ``seed`` <= ``mask`` everywhere. Vincent's hybrid algorithm (IEEE Trans. Image
Process. 2, 176, 1993) with the 26-neighbourhood: a raster and an anti-raster scan of
geodesic dilations, then a queue of the voxels that can still raise a neighbour. The result
takes only values of the inputs (maxima and minima), so it is the reference's exactly.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def _neighbours(ny, nx):
    """Flat offsets of the 26-neighbourhood in an array of rows ``nx`` and planes ``ny * nx``,
    those before the voxel in raster order first (13 of them)."""
    out = np.empty(26, dtype=np.int64)
    n = 0
    for dz in range(-1, 2):
        for dy in range(-1, 2):
            for dx in range(-1, 2):
                if 9 * dz + 3 * dy + dx < 0:
                    out[n] = (dz * ny + dy) * nx + dx
                    n += 1
    for k in range(13):
        out[13 + k] = -out[12 - k]
    return out


@numba.njit(cache=True)
def reconstruct_dilation(seed, mask):
    """Reconstruction by dilation of ``seed`` under ``mask`` (float32 (nz, ny, nx))."""
    nz, ny, nx = mask.shape
    # A frame of -inf around both: the frame never raises a voxel, nor is raised (it equals
    # its mask), so the scans need no bounds checks.
    pz, py, px = nz + 2, ny + 2, nx + 2
    out = np.full((pz, py, px), -np.inf, dtype=np.float32)
    limit = np.full((pz, py, px), -np.inf, dtype=np.float32)
    out[1:-1, 1:-1, 1:-1] = seed
    limit[1:-1, 1:-1, 1:-1] = mask
    out, limit = out.ravel(), limit.ravel()
    offsets = _neighbours(py, px)
    # A ring buffer of voxels to propagate from, grown when full (a voxel raised twice is
    # queued twice).
    queue = np.empty(max(1024, out.size // 8), dtype=np.int64)
    head, count = 0, 0
    for sweep in range(2):
        first, last = (0, 13) if sweep == 0 else (13, 26)
        for zi in range(nz):
            for yi in range(ny):
                z = zi + 1 if sweep == 0 else nz - zi
                y = yi + 1 if sweep == 0 else ny - yi
                row = (z * py + y) * px
                for xi in range(nx):
                    index = row + (xi + 1 if sweep == 0 else nx - xi)
                    value = out[index]
                    for n in range(first, last):
                        value = max(value, out[index + offsets[n]])
                    value = min(value, limit[index])
                    out[index] = value
                    if sweep == 1:
                        # A neighbour still below this voxel and its mask can be raised.
                        for n in range(first, last):
                            other = index + offsets[n]
                            if out[other] < value and out[other] < limit[other]:
                                queue, head = _push(queue, head, count, index)
                                count += 1
                                break
    while count > 0:
        index = queue[head]
        head = (head + 1) % len(queue)
        count -= 1
        value = out[index]
        for n in range(26):
            other = index + offsets[n]
            if out[other] < value and out[other] != limit[other]:
                out[other] = min(value, limit[other])
                queue, head = _push(queue, head, count, other)
                count += 1
    return out.reshape(pz, py, px)[1:-1, 1:-1, 1:-1].copy()


@numba.njit(cache=True)
def _push(queue, head, count, index):
    """Append ``index`` to the ring buffer holding ``count`` entries from ``head``; returns
    the buffer (twice as long, unrolled, when it was full) and its head."""
    if count == len(queue):
        grown = np.empty(2 * len(queue), dtype=np.int64)
        for k in range(count):
            grown[k] = queue[(head + k) % len(queue)]
        queue, head = grown, 0
    queue[(head + count) % len(queue)] = index
    return queue, head
