"""Plain-Python references of every numba kernel: the oracles, in one place.

Each module mirrors one kernel module with the same functions, arguments and results, written
for clarity rather than speed (brute-force neighbour searches, ``numpy.linalg`` where the
kernels use closed forms). Only the tests, which check the kernels against them on small
inputs, and ``make bench``, which times them as the straightforward implementation, import
them: no module of the library does (``engine="python"`` runs the kernels uncompiled, see
:mod:`bridges._engine`), so that the oracles stay independent of what they check.

- :mod:`bridges._reference.bridges`: ``bridges._bridge_kernels`` (supports, descriptors)
- :mod:`bridges._reference.shaking`: ``bridges.shaking._kernels`` (one shaking cycle, base)
- :mod:`bridges._reference.imaging`: ``bridges.imaging._fit_kernels`` (edge-fit equations) and
  ``bridges.imaging._morphology_kernels`` (distance map, reconstruction, watershed)
"""
