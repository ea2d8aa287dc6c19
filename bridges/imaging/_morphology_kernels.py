"""Grey-level morphological reconstruction by dilation, the watershed and the Euclidean
distance transform: numba kernels.

Their references are :func:`bridges._reference.imaging.reconstruct_dilation` (scikit-image's,
which sorts every voxel and is the slowest step of the default noise removal),
:func:`bridges._reference.imaging.watershed` and
:func:`bridges._reference.imaging.distance_to_void` (scipy's, 5x slower).

Private module. Inputs are C-contiguous arrays of one 3-D shape, validated by the caller.
The reconstruction (float32, ``seed`` <= ``mask`` everywhere) is Vincent's hybrid algorithm
(IEEE Trans. Image Process. 2, 176, 1993) with the 26-neighbourhood: raster and anti-raster
scans of geodesic dilations, then a queue of the voxels that can still raise a neighbour.
The result takes only values of the inputs (maxima and minima), so it is the reference's
exactly. The watershed is Meyer's flooding with ridge lines (:func:`watershed`); the distance
transform is separable and exact (:func:`distance_to_void`).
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


# Raster and anti-raster scan pairs before the queue, by what is reconstructed (the fewest
# in time, on the bench scan of Finney's packing at 20 voxels per diameter, 120^3; the result
# is the same whatever the count). A pair costs ~25 ms there and a queued voxel ~0.5 us:
# how many pairs pay depends on how far values must travel against the scans' directions.
# Opening of the noise removal: 132, 111, 125 ms for 1, 2, 3 pairs; its closing (filling the
# void's noise pits): 367, 281, 254, 250 ms for 1-4; h-maxima of the distance map: 73, 96 ms
# for 1, 2.
SCAN_PAIRS_OPENING = 2
SCAN_PAIRS_CLOSING = 3
SCAN_PAIRS_MAXIMA = 1


@numba.njit(cache=True)
def reconstruct_dilation(seed, mask, scan_pairs):
    """Reconstruction by dilation of ``seed`` under ``mask`` (float32 (nz, ny, nx)), with
    ``scan_pairs`` raster and anti-raster scans before the queue (the SCAN_PAIRS constants)."""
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
    # Each scan goes row by row. Of a voxel's 13 neighbours before it in the scan's order, 12
    # lie in rows already done: their maximum is taken for the whole row at once (contiguous,
    # so vectorised); the 13th, the voxel before it in its own row, follows in a second,
    # sequential pass along the row. The maxima and minima are those of the voxel-by-voxel
    # scan, in another order.
    above = np.empty(nx, dtype=np.float32)
    raising = np.empty(nx, dtype=np.bool_)
    for scan in range(2 * scan_pairs):
        sweep = scan % 2
        # offsets[12] (the row's previous voxel) and offsets[13] (its next) are the in-row ones
        first, last = (0, 12) if sweep == 0 else (14, 26)
        for zi in range(nz):
            for yi in range(ny):
                z = zi + 1 if sweep == 0 else nz - zi
                y = yi + 1 if sweep == 0 else ny - yi
                row = (z * py + y) * px + 1
                above[:] = out[row:row + nx]
                for n in range(first, last):
                    start = row + offsets[n]
                    for xi in range(nx):
                        above[xi] = max(above[xi], out[start + xi])
                if sweep == 0:
                    previous = out[row - 1]
                    for xi in range(nx):
                        previous = min(max(above[xi], previous), limit[row + xi])
                        out[row + xi] = previous
                    continue
                following = out[row + nx]
                for xi in range(nx - 1, -1, -1):
                    following = min(max(above[xi], following), limit[row + xi])
                    out[row + xi] = following
                if scan < 2 * scan_pairs - 1:
                    continue
                # A neighbour after the voxel, still below it and its mask, can be raised
                # (marked for the row at once, as above, then queued).
                raising[:] = False
                for n in range(13, 26):
                    start = row + offsets[n]
                    for xi in range(nx):
                        other = out[start + xi]
                        raising[xi] |= (other < out[row + xi]) & (other < limit[start + xi])
                for xi in range(nx - 1, -1, -1):
                    if raising[xi]:
                        queue, head = _push(queue, head, count, row + xi)
                        count += 1
    while count > 0:
        index = queue[head]
        head = head + 1 if head + 1 < len(queue) else 0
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
    tail = head + count
    queue[tail if tail < len(queue) else tail - len(queue)] = index
    return queue, head


def watershed(image, markers, mask):
    """Marker-based watershed of ``image`` (float32) inside ``mask`` (bool), with ridge lines:
    :func:`_flood`, on the grey levels that occur in the mask or under a marker (NumPy's
    ``unique``, hashed, is 15x quicker here than the sort of numba's)."""
    levels = np.unique(image[mask | (markers > 0)])
    return _flood(image, markers, mask, levels)


@numba.njit(cache=True)
def _flood(image, markers, mask, levels):
    """Marker-based watershed of ``image`` (float32) inside ``mask`` (bool), with ridge lines;
    ``levels``: the sorted distinct values of ``image`` in the mask or under a marker.

    Meyer's flooding, 6-neighbourhood: the marker voxels (``markers`` > 0, int32) are queued
    first, in raster order; the lowest queued voxel (the earliest queued among equals) is
    taken next. A taken voxel whose labelled neighbours carry two different labels is a
    ridge voxel (0) and floods no further; any other takes its neighbours' label and queues
    its unqueued neighbours in the mask. Each voxel is queued once. The order is total
    (value, then queueing time), so the labels do not depend on how the queue is kept: here
    one first-in first-out list per grey level (the levels of a distance map are few), the
    lowest non-empty level taken first, which is a priority queue's order exactly.
    """
    nz, ny, nx = image.shape
    pz, py, px = nz + 2, ny + 2, nx + 2
    # A frame outside the mask around every array: no bounds checks.
    inside = np.zeros((pz, py, px), dtype=np.bool_)
    inside[1:-1, 1:-1, 1:-1] = mask
    labels = np.zeros((pz, py, px), dtype=np.int32)
    labels[1:-1, 1:-1, 1:-1] = markers
    flat = np.zeros((pz, py, px), dtype=np.float32)
    flat[1:-1, 1:-1, 1:-1] = image
    inside, labels, flat = inside.ravel(), labels.ravel(), flat.ravel()
    queued = labels > 0
    offsets = np.array([-py * px, -px, -1, 1, px, py * px], dtype=np.int64)
    # The lists: first and last voxel of each level's, and each voxel's successor in its own.
    first = np.full(len(levels), -1, dtype=np.int64)
    last = np.full(len(levels), -1, dtype=np.int64)
    successor = np.full(flat.size, -1, dtype=np.int64)
    lowest = len(levels)
    for index in range(flat.size):
        if queued[index]:
            lowest = min(lowest, _append(index, np.searchsorted(levels, flat[index]), first,
                                         last, successor))
    while lowest < len(levels):
        index = first[lowest]
        if index < 0:
            lowest += 1
            continue
        first[lowest] = successor[index]
        label = labels[index]
        if label == 0:
            for n in range(6):
                other = labels[index + offsets[n]]
                if other > 0:
                    if label == 0:
                        label = other
                    elif other != label:
                        label = -1
                        break
            if label <= 0:
                continue  # a ridge voxel
            labels[index] = label
        for n in range(6):
            other = index + offsets[n]
            if inside[other] and not queued[other]:
                queued[other] = True
                lowest = min(lowest, _append(other, np.searchsorted(levels, flat[other]),
                                             first, last, successor))
    return labels.reshape(pz, py, px)[1:-1, 1:-1, 1:-1].copy()


@numba.njit(cache=True, inline="always")
def _append(index, level, first, last, successor):
    """Put voxel ``index`` at the end of the list of ``level``; returns the level."""
    if first[level] < 0:
        first[level] = index
    else:
        successor[last[level]] = index
    last[level] = index
    return level


@numba.njit(cache=True)
def label_moments(values, labels):
    """Per label (row = label, 0 the background): voxel count, sum of ``values`` clipped to
    [0, 1], and that weight's sums times z, y and x, accumulated in the arrays' order as
    ``numpy.bincount`` (and so ``scipy.ndimage.sum_labels``) does."""
    nz, ny, nx = labels.shape
    sums = np.zeros((labels.max() + 1 if labels.size else 1, 5))
    for z in range(nz):
        for y in range(ny):
            for x in range(nx):
                label = labels[z, y, x]
                weight = min(max(np.float64(values[z, y, x]), 0.0), 1.0)
                sums[label, 0] += 1.0
                sums[label, 1] += weight
                sums[label, 2] += weight * z
                sums[label, 3] += weight * y
                sums[label, 4] += weight * x
    return sums


@numba.njit(cache=True)
def distance_to_void(binary):
    """Euclidean distance (voxels, float64) of every voxel of ``binary`` (bool) to the nearest
    False voxel, 0 on those; ``scipy.ndimage.distance_transform_edt``'s values exactly, for an
    array holding at least one False voxel (the caller's to check).

    Separable exact transform (Felzenszwalb & Huttenlocher, Theory Comput. 8, 415, 2012): the
    squared distance along x by two scans of each row, then along y and along z the lower
    envelope of the parabolas (q - v)^2 + f(v). Squared distances are integers, exact in
    float64, so the square roots are scipy's to the last bit.
    """
    nz, ny, nx = binary.shape
    big = np.inf
    squared = np.empty((nz, ny, nx))
    for z in range(nz):
        for y in range(ny):
            run = big
            for x in range(nx):
                run = 0.0 if not binary[z, y, x] else run + 1.0
                squared[z, y, x] = run
            run = big
            for x in range(nx - 1, -1, -1):
                run = 0.0 if not binary[z, y, x] else run + 1.0
                squared[z, y, x] = min(squared[z, y, x], run) ** 2
    longest = max(nz, ny)
    line = np.empty(longest)
    out = np.empty(longest)
    apex = np.empty(longest, dtype=np.int64)
    bound = np.empty(longest + 1)
    # Along y, a plane at a time; along z, a slab (z, x) at a time gathered into a buffer
    # whose rows are contiguous, so that the columns are read from cache.
    for z in range(nz):
        for x in range(nx):
            for y in range(ny):
                line[y] = squared[z, y, x]
            _envelope(line, ny, out, apex, bound)
            for y in range(ny):
                squared[z, y, x] = out[y]
    slab = np.empty((nz, nx))
    for y in range(ny):
        slab[:, :] = squared[:, y, :]
        for x in range(nx):
            for z in range(nz):
                line[z] = slab[z, x]
            _envelope(line, nz, out, apex, bound)
            for z in range(nz):
                squared[z, y, x] = np.sqrt(out[z])
    return squared


@numba.njit(cache=True, inline="always")
def _envelope(f, n, out, apex, bound):
    """out[q] = min over v of (q - v)^2 + f[v], q and v in [0, n) (f may hold inf): the lower
    envelope of the parabolas with apex (v, f[v]) (``apex``), between ``bound`` points."""
    k = -1
    for q in range(n):
        if f[q] == np.inf:
            continue
        while k >= 0:
            v = apex[k]
            s = ((f[q] + q * q) - (f[v] + v * v)) / (2.0 * (q - v))
            if s > bound[k]:
                break
            k -= 1
        if k < 0:
            k = 0
            bound[0] = -np.inf
        else:
            k += 1
            bound[k] = s
        apex[k] = q
        bound[k + 1] = np.inf
    if k < 0:
        for q in range(n):
            out[q] = np.inf
        return
    j = 0
    for q in range(n):
        while bound[j + 1] < q:
            j += 1
        v = apex[j]
        out[q] = (q - v) * (q - v) + f[v]
