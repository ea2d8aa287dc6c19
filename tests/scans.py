"""Synthetic scans of Finney's packing and of shaken packings, for the segmentation tests.

Truth: Finney's measured packing of 176 ball bearings (diameter 2 units, real contacts),
rendered at a given number of voxels per diameter with the reference imaging conditions (blur
of one voxel, noise 8 % of the contrast, slow drift), supersampled partial volume so that
the image model differs from the segmentation's edge model. Or a shaken packing of the
paper-scale archive, scanned with the experiment's imperfections (:func:`shaken_scan`).
"""

import numpy as np

import bridges as br
from bridges import archive
from bridges.imaging import Blur, Cupping, Drift, GaussianNoise, PartialVolume, Scene, render
from bridges.paths import ROOT

ISSUE_EFFECTS = (PartialVolume("supersampled", 4), Blur(1.0), GaussianNoise(0.08, seed=11),
                 Drift(0.1, axis="z"))


def finney_scan(voxels_per_diameter, size, effects=ISSUE_EFFECTS, shift=(0.0, 0.0, 0.0)):
    """Finney's packing in a cube of ``size`` voxels about its middle: outer grains are cut."""
    h = 2.0 / voxels_per_diameter
    origin = tuple(-(size - 1) / 2 * h + np.asarray(shift) * h)
    scene = Scene(voxel_size=h, shape=(size, size, size), origin=origin, effects=effects)
    return render(br.datasets.finney(), scene), h, origin


# The "experiment" scan's imperfections (params/scenes/experiment_mono.toml): blur, cupping,
# drift and 12 % noise.
EXPERIMENT_EFFECTS = (Blur(1.0), Cupping(0.08), Drift(0.05, axis="z"),
                      GaussianNoise(0.12, seed=1))


def shaken_scan(voxels_per_diameter, box, corner=(0.0, 0.0, 0.0), tiles=(1, 1)):
    """A shaken packing of the paper-scale archive (the first run at phi 0.60, 1630 grains in
    a 10 x 10 periodic box, tiled ``tiles`` laterally), scanned on the box ``box`` (x, y, z
    extents in diameters, from ``corner``) with the experiment's imperfections: grains across
    its faces are cut. Returns (volume, voxel size, origin)."""
    cell = archive.read(ROOT / "paper" / "data" / "simulations", phi=0.6,
                        runs=[0]).configurations[0].packing()
    wrapped = cell.centres.copy()
    wrapped[:, :2] %= 10.0  # into the periodic box before it is repeated
    shifts = np.array([[i * 10.0, j * 10.0, 0.0] for i in range(tiles[0])
                       for j in range(tiles[1])])
    packing = br.Packing((wrapped[None] + shifts[:, None]).reshape(-1, 3),
                         np.tile(cell.radii, len(shifts)))
    h = 1.0 / voxels_per_diameter
    shape = tuple(round(extent / h) for extent in box[::-1])
    origin = tuple(np.asarray(corner, dtype=float) + 0.5 * h)
    scene = Scene(voxel_size=h, shape=shape, origin=origin, effects=EXPERIMENT_EFFECTS)
    return render(packing, scene), h, origin
