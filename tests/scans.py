"""Synthetic scans of Finney's packing, for the segmentation tests.

Truth: Finney's measured packing of 176 ball bearings (diameter 2 units, real contacts),
rendered at a given number of voxels per diameter with the reference imaging conditions (blur
of one voxel, noise 8 % of the contrast, slow drift), supersampled partial volume so that
the image model differs from the segmentation's edge model.
"""

import numpy as np

import bridges as br
from bridges.imaging import Blur, Drift, GaussianNoise, PartialVolume, Scene, render

ISSUE_EFFECTS = (PartialVolume("supersampled", 4), Blur(1.0), GaussianNoise(0.08, seed=11),
                 Drift(0.1, axis="z"))


def finney_scan(voxels_per_diameter, size, effects=ISSUE_EFFECTS, shift=(0.0, 0.0, 0.0)):
    """Finney's packing in a cube of ``size`` voxels about its middle: outer grains are cut."""
    h = 2.0 / voxels_per_diameter
    origin = tuple(-(size - 1) / 2 * h + np.asarray(shift) * h)
    scene = Scene(voxel_size=h, shape=(size, size, size), origin=origin, effects=effects)
    return render(br.datasets.finney(), scene), h, origin
