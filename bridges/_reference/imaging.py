"""NumPy references of the imaging kernels: :mod:`bridges.imaging._fit_kernels` (the edge fit:
its shell, the neighbours' balls, the normal equations and one grain's fit) and
:mod:`bridges.imaging._morphology_kernels` (distance transform, reconstruction, watershed)."""

from __future__ import annotations

import numpy as np

from bridges.imaging import _fit_kernels as _kernels
from bridges.imaging import _occupancy
from bridges.imaging._fit_kernels import N_PARAMS

__all__ = ["N_PARAMS", "add_blurred_ball", "distance_to_void", "fit_sphere", "label_moments",
           "neighbour_occupancy", "normal_equations", "reconstruct_dilation", "shell_points",
           "watershed"]


def normal_equations(points, values, others, local, weights, params, scale):
    """NumPy reference of :func:`bridges.imaging._fit_kernels.normal_equations`."""
    delta = points - params[:3]
    r = np.maximum(np.sqrt(np.einsum("ij,ij->i", delta, delta)), 1e-9)
    f, d_rho, d_radius, d_sigma = _occupancy.ball_profile_derivatives(r, params[3], params[4],
                                                                       tabulated=True)
    a, b, offset_trend, contrast_trend = params[5], params[6], params[7:10], params[10:13]
    gain = a * (1.0 + local @ contrast_trend)
    total = f + others
    jacobian = np.hstack([(-gain * d_rho / r)[:, None] * delta, (gain * d_radius)[:, None],
                          (gain * d_sigma)[:, None], (gain / a * total)[:, None],
                          np.ones((len(r), 1)), local, (a * total)[:, None] * local])
    residual = b + local @ offset_trend + gain * total - values
    ratio2 = (residual / scale) ** 2
    weight = weights / (1.0 + ratio2)
    normal = jacobian.T @ (weight[:, None] * jacobian)
    gradient = jacobian.T @ (weight * residual)
    return float(np.sum(weights * np.log1p(ratio2))), normal, gradient


def fit_sphere(points, values, others, local, weights, params, free, scale, prior, stiffness,
               reach, converged):
    """Reference of :func:`bridges.imaging._fit_kernels.fit_sphere`, on NumPy arrays and
    :func:`normal_equations`."""
    k = _kernels
    start = params[k.CENTRE].copy()

    def equations(p):
        cost, normal, gradient = normal_equations(points, values, others, local, weights, p,
                                                  scale)
        if stiffness > 0:
            cost += stiffness * (p[k.RADIUS] - prior) ** 2 / scale**2
            normal[k.RADIUS, k.RADIUS] += stiffness
            gradient[k.RADIUS] += stiffness * (p[k.RADIUS] - prior)
        return cost, normal, gradient

    def plausible(trial):
        return bool(np.all(np.isfinite(trial)) and 0 < trial[k.RADIUS] < k.MAX_RADIUS_RATIO * reach
                    and k.MIN_SIGMA < trial[k.SIGMA] < reach
                    and np.linalg.norm(trial[k.CENTRE] - start) < k.MAX_TRIAL_SHIFT * reach)

    cost, normal, gradient = equations(params)
    damping = k.DAMPING_START
    for _ in range(k.MAX_ITERATIONS):
        system = normal[np.ix_(free, free)]
        try:
            step = np.linalg.solve(system + damping * np.diag(np.diag(system)), -gradient[free])
        except np.linalg.LinAlgError:
            return params, False
        trial = params.copy()
        trial[free] += step
        if not plausible(trial):
            damping *= k.DAMPING_FACTOR
            continue
        if np.max(np.abs(step[k.CENTRE])) < converged:  # always free, first
            return trial, True
        trial_cost, trial_normal, trial_gradient = equations(trial)
        if trial_cost < cost:
            params, cost, normal, gradient = trial, trial_cost, trial_normal, trial_gradient
            damping = max(damping / k.DAMPING_FACTOR, k.DAMPING_FLOOR)
        else:
            damping *= k.DAMPING_FACTOR
            if damping > k.DAMPING_CEILING:
                break
    return params, True


def neighbour_occupancy(points, centres, radii, sigmas):
    """NumPy reference of :func:`bridges.imaging._fit_kernels.neighbour_occupancy`."""
    total = np.zeros(len(points))
    for centre, radius, sigma in zip(centres, radii, sigmas, strict=True):
        delta = points - centre
        total += _occupancy.blurred_ball(np.sqrt(np.einsum("ij,ij->i", delta, delta)), radius,
                                         sigma, tabulated=True)
    return total


def add_blurred_ball(model, corner, dz, dy, dx, radius, sigma):
    """NumPy reference of :func:`bridges.imaging._fit_kernels.add_blurred_ball`."""
    rho = np.sqrt(dz[:, None, None] ** 2 + dy[None, :, None] ** 2 + dx[None, None, :] ** 2)
    box = tuple(slice(c, c + len(d)) for c, d in zip(corner, (dz, dy, dx), strict=True))
    model[box] += _occupancy.blurred_ball(rho, radius, sigma, tabulated=True).astype(np.float32)


def shell_points(image, corner, dz, dy, dx, centre, radius, shell, stride, taper):
    """NumPy reference of :func:`bridges.imaging._fit_kernels.shell_points`."""
    rho = np.sqrt(dz[:, None, None] ** 2 + dy[None, :, None] ** 2 + dx[None, None, :] ** 2)
    depth = shell - np.abs(rho - radius)
    keep = depth > 0
    if stride == 2:
        parity = (np.floor(dz)[:, None, None] + np.floor(dy)[None, :, None]
                  + np.floor(dx)[None, None, :]) % 2
        keep &= parity == 0
    k, j, i = np.nonzero(keep)
    offsets = np.column_stack([dx[i], dy[j], dz[k]])
    box = tuple(slice(c, c + len(d)) for c, d in zip(corner, (dz, dy, dx), strict=True))
    return (offsets + centre, image[box][keep].astype(np.float64), offsets * (1.0 / radius),
            stride * np.minimum(depth[keep] / taper, 1.0))


def distance_to_void(binary):
    """Reference of :func:`bridges.imaging._morphology_kernels.distance_to_void`: scipy's
    Euclidean distance transform (float64)."""
    from scipy import ndimage

    return ndimage.distance_transform_edt(binary)


def reconstruct_dilation(seed, mask, scan_pairs):
    """Reference of :func:`bridges.imaging._morphology_kernels.reconstruct_dilation`:
    scikit-image's reconstruction by dilation (26-neighbourhood), float32 (``scan_pairs``,
    the kernel's cost parameter, is unused)."""
    from skimage import morphology  # only when the reference runs: import stays light

    return morphology.reconstruction(seed, mask, method="dilation").astype(np.float32)


def watershed(image, markers, mask):
    """Pure-Python reference of :func:`bridges.imaging._morphology_kernels.watershed`: the
    same flooding with :mod:`heapq` and (value, queueing time, voxel) entries."""
    import heapq

    shape = image.shape
    labels = np.asarray(markers, dtype=np.int32).copy()
    queued = labels > 0
    values = np.asarray(image, dtype=np.float32)
    heap, age = [], 0
    for voxel in zip(*np.nonzero(queued), strict=True):  # raster order
        heap.append((float(values[voxel]), age, voxel))
        age += 1
    heapq.heapify(heap)
    steps = [(-1, 0, 0), (0, -1, 0), (0, 0, -1), (0, 0, 1), (0, 1, 0), (1, 0, 0)]

    def neighbours(voxel):
        for step in steps:
            other = tuple(int(v + s) for v, s in zip(voxel, step, strict=True))
            if all(0 <= o < n for o, n in zip(other, shape, strict=True)):
                yield other

    while heap:
        _, _, voxel = heapq.heappop(heap)
        if labels[voxel] == 0:
            around = {int(labels[other]) for other in neighbours(voxel)} - {0}
            if len(around) != 1:
                continue  # a ridge voxel
            labels[voxel] = around.pop()
        for other in neighbours(voxel):
            if mask[other] and not queued[other]:
                queued[other] = True
                heapq.heappush(heap, (float(values[other]), age, other))
                age += 1
    return labels


def label_moments(values, labels):
    """NumPy reference of :func:`bridges.imaging._morphology_kernels.label_moments`, by
    ``numpy.bincount``."""
    flat = labels.ravel()
    weight = np.clip(values.astype(np.float64), 0.0, 1.0).ravel()
    count = int(labels.max()) + 1 if labels.size else 1
    z, y, x = (np.broadcast_to(axis, labels.shape).ravel() for axis in np.ogrid[
        tuple(slice(0, n) for n in labels.shape)])
    columns = [np.ones(flat.size), weight, weight * z, weight * y, weight * x]
    return np.stack([np.bincount(flat, weights=c, minlength=count) for c in columns], axis=1)
