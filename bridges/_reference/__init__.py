"""Plain-Python references of every numba kernel: the oracles, in one place.

Each module mirrors one kernel module with the same functions, arguments and results, written
for clarity rather than speed (brute-force neighbour searches, ``numpy.linalg`` where the
kernels use closed forms). ``engine="python"`` (see :mod:`bridges._engine`) runs them in
place of the kernels; the tests check the kernels against them on small inputs and
``make bench`` times them as the straightforward implementation.

- :mod:`bridges._reference.bridges`: ``bridges._bridge_kernels`` (supports, descriptors)
- :mod:`bridges._reference.shaking`: ``bridges.shaking._kernels`` (one shaking cycle, base)
- :mod:`bridges._reference.imaging`: ``bridges.imaging._fit_kernels`` (edge-fit equations)
"""
