"""Grey-level morphological reconstruction by dilation, and the watershed: numba kernels.

Their references are :func:`bridges._reference.imaging.reconstruct_dilation` (scikit-image's,
which sorts every voxel and is the slowest step of the default noise removal) and
:func:`bridges._reference.imaging.watershed`.

Private module. Inputs are C-contiguous arrays of one 3-D shape, validated by the caller.
The reconstruction (float32, ``seed`` <= ``mask`` everywhere) is Vincent's hybrid algorithm
(IEEE Trans. Image Process. 2, 176, 1993) with the 26-neighbourhood: a raster and an
anti-raster scan of geodesic dilations, then a queue of the voxels that can still raise a
neighbour. The result takes only values of the inputs (maxima and minima), so it is the
reference's exactly. The watershed is Meyer's flooding with ridge lines (:func:`watershed`).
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


@numba.njit(cache=True)
def _sift_up(values, ages, items, child):
    """Restore the heap order (smallest (value, age) first) from ``child`` upwards."""
    while child > 0:
        parent = (child - 1) // 2
        if values[child] < values[parent] or (values[child] == values[parent]
                                              and ages[child] < ages[parent]):
            values[child], values[parent] = values[parent], values[child]
            ages[child], ages[parent] = ages[parent], ages[child]
            items[child], items[parent] = items[parent], items[child]
            child = parent
        else:
            return


@numba.njit(cache=True)
def _sift_down(values, ages, items, size):
    """Restore the heap order from the root downwards, over the first ``size`` entries."""
    i = 0
    while True:
        smallest = i
        for child in (2 * i + 1, 2 * i + 2):
            if child < size and (values[child] < values[smallest] or (
                    values[child] == values[smallest] and ages[child] < ages[smallest])):
                smallest = child
        if smallest == i:
            return
        values[i], values[smallest] = values[smallest], values[i]
        ages[i], ages[smallest] = ages[smallest], ages[i]
        items[i], items[smallest] = items[smallest], items[i]
        i = smallest


@numba.njit(cache=True)
def watershed(image, markers, mask):
    """Marker-based watershed of ``image`` (float32) inside ``mask`` (bool), with ridge lines.

    Meyer's flooding with a priority queue, 6-neighbourhood: the marker voxels (``markers`` >
    0, int32) are queued first, in raster order; the lowest queued voxel (the earliest queued
    among equals) is taken next. A taken voxel whose labelled neighbours carry two different
    labels is a ridge voxel (0) and floods no further; any other takes its neighbours' label
    and queues its unqueued neighbours in the mask. Each voxel is queued once, so the cost is
    that of one heap operation per voxel. The order is total (value, then queueing time), so
    the labels do not depend on the heap's layout.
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
    capacity = max(1024, int(np.count_nonzero(queued)) + 1024)
    values = np.empty(capacity, dtype=np.float32)
    ages = np.empty(capacity, dtype=np.int64)
    items = np.empty(capacity, dtype=np.int64)
    size, age = 0, 0
    for index in range(flat.size):
        if queued[index]:
            values[size], ages[size], items[size] = flat[index], age, index
            size += 1
            age += 1
    # Markers were queued in raster order with increasing ages: build the heap bottom-up.
    for child in range(size):
        _sift_up(values, ages, items, child)
    while size > 0:
        index = items[0]
        size -= 1
        values[0], ages[0], items[0] = values[size], ages[size], items[size]
        _sift_down(values, ages, items, size)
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
                if size == capacity:
                    capacity *= 2
                    values = _grown(values, capacity)
                    ages = _grown(ages, capacity)
                    items = _grown(items, capacity)
                values[size], ages[size], items[size] = flat[other], age, other
                _sift_up(values, ages, items, size)
                size += 1
                age += 1
    return labels.reshape(pz, py, px)[1:-1, 1:-1, 1:-1].copy()


@numba.njit(cache=True)
def _grown(array, capacity):
    """``array`` copied into a new array of ``capacity`` entries."""
    out = np.empty(capacity, dtype=array.dtype)
    out[:len(array)] = array
    return out
