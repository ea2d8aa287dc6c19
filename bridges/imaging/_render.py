"""Synthetic tomograms of a packing: partial-volume occupancy, then the scene's effects."""

from __future__ import annotations

import numpy as np

from bridges._packing import Packing
from bridges.imaging import _occupancy
from bridges.imaging._scene import Scene

__all__ = ["occupancy", "render"]


def _check(packing, scene) -> None:
    if not isinstance(packing, Packing):
        raise ValueError(f"expected a bridges.Packing, got {type(packing).__name__}")
    if not isinstance(scene, Scene):
        raise ValueError(f"expected a bridges.imaging.Scene, got {type(scene).__name__}")


def occupancy(packing: Packing, scene: Scene) -> np.ndarray:
    """Fraction of each voxel covered by grains, float32 (z, y, x) in [0, 1].

    Each grain is rendered only inside its own bounding box, so the cost grows with the
    number of grains times the voxels per grain, not with the volume. Grains are combined by
    summing their fractions and clipping at 1: exact for disjoint grains (their fractions in a
    shared voxel add), and never above 1 where measured grains overlap slightly.

    Parameters
    ----------
    packing : Packing
    scene : Scene
        Its grid, and its :class:`~bridges.imaging.PartialVolume` model.

    Returns
    -------
    ndarray of float32, shape (nz, ny, nx)
    """
    _check(packing, scene)
    h = scene.voxel_size
    origin, shape = scene.grid(packing.centres, packing.radii)
    model = scene.partial_volume
    volume = np.zeros(shape, dtype=np.float32)
    for centre, radius in zip((packing.centres - origin) / h, packing.radii / h, strict=True):
        box = _occupancy.voxel_box(centre, radius, shape)
        if box is None:
            continue
        slices, grid = box
        if model.method == "analytic":
            fraction = _occupancy.analytic_fraction(grid, radius)
        elif model.method == "supersampled":
            fraction = _occupancy.supersampled_fraction(grid, radius, model.samples)
        else:
            fraction = _occupancy.exact_fraction(grid, radius)
        volume[slices] += fraction.astype(np.float32)
    np.clip(volume, 0.0, 1.0, out=volume)
    return volume


def render(packing: Packing, scene: Scene) -> np.ndarray:
    """A synthetic tomogram of ``packing`` as ``scene`` calls for.

    The partial-volume occupancy (:func:`occupancy`) is mapped to grey levels
    ``void_value + contrast * occupancy``; then each effect listed in ``scene.effects`` runs,
    in order. An effect that is not listed never runs.

    Parameters
    ----------
    packing : Packing
        Grains in the length units of ``scene.voxel_size``. Periodicity is ignored: the volume
        shows the grains where their centres are.
    scene : Scene

    Returns
    -------
    ndarray of float32, shape (nz, ny, nx)
        Voxel (k, j, i) is centred on ``origin + (i, j, k) * voxel_size`` (x, y, z), the
        scikit-image convention of (plane, row, column) axes.

    Examples
    --------
    >>> import bridges as br
    >>> from bridges.imaging import Scene, Blur
    >>> p = br.Packing([[0.0, 0.0, 0.0]], 1.0)
    >>> vol = br.render(p, Scene(voxel_size=0.25, effects=[Blur(1.0)]))
    >>> vol.dtype, vol.shape
    (dtype('float32'), (15, 15, 15))
    """
    volume = occupancy(packing, scene)
    volume *= np.float32(scene.contrast)
    volume += np.float32(scene.void_value)
    for effect in scene.post_effects:
        volume = effect.apply(volume, scene)
    return volume
