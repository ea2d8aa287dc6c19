"""Bridges found from a segmented synthetic scan against the bridges of the true packing."""

import numpy as np
import pytest

import bridges as br
from bridges.imaging import Blur, Drift, GaussianNoise, PartialVolume, Scene


def _segmented_finney(voxels_per_diameter, size):
    truth = br.datasets.finney()  # diameter 2 units
    h = 2.0 / voxels_per_diameter
    scene = Scene(voxel_size=h, shape=(size,) * 3, origin=(-(size - 1) / 2 * h,) * 3,
                  effects=[PartialVolume("supersampled", 4), Blur(1.0),
                           GaussianNoise(0.08, seed=1), Drift(0.1)])
    found = br.segment(br.render(truth, scene), h, origin=scene.origin)
    return truth, found


def _agreement(truth, found, tol):
    mapping = br.match_grains(truth, found, 0.5)
    return br.bridge_agreement(br.find_bridges(truth, tol=tol),
                               br.find_bridges(found, tol=tol), mapping)


def _marginal_grains(packing, tol, shift, grow):
    """Grains whose stabilising triplet changes when any one grain moves by ``shift`` along an
    axis or its radius changes by ``grow``: their support is decided within that error."""
    reference = br.supports(packing, tol=tol)
    marginal = np.zeros(len(packing), dtype=bool)
    for grain in range(len(packing)):
        for axis in range(4):
            for sign in (-1.0, 1.0):
                centres, radii = packing.centres.copy(), packing.radii.copy()
                if axis < 3:
                    centres[grain, axis] += sign * shift
                else:
                    radii[grain] += sign * grow
                moved = br.Packing(centres, radii, box=packing.box, floor=packing.floor,
                                   fixed=packing.fixed)
                marginal |= np.any(br.supports(moved, tol=tol) != reference, axis=1)
    return marginal


def _bridges(packing, tol, relabel):
    """Each bridge's members mapped to its base, in the grain numbers ``relabel`` gives."""
    return {frozenset(relabel[b.members].tolist()): frozenset(relabel[b.base].tolist())
            for b in br.find_bridges(packing, tol=tol)}


def test_bridges_survive_segmentation_at_10_voxels_per_diameter(coarse_scan):
    # The shared coarse scan (partial volume, blur, noise, drift) at 10 voxels per diameter.
    *_, result = coarse_scan
    agreement = _agreement(br.datasets.finney(), result.packing, 0.02)
    assert agreement.n_reference >= 10
    assert agreement.fraction_identical >= 0.85


@pytest.mark.slow
def test_bridges_decided_beyond_the_segmentation_error_are_identical_at_20_voxels_per_diameter():
    """Every true bridge none of whose grains has its support decided within the measured
    segmentation error is found with its members and base, and every bridge the segmentation
    adds or changes holds such a marginal grain.

    Identical bridges for all is more than the geometry supports: a grain can rest on a
    triplet whose contact normals are nearly coplanar (in this packing one flips under a
    displacement of 0.004 voxel, a seventh of the rms centre error), or on a contact whose gap
    lies within the error of the tolerance.
    """
    truth, found = _segmented_finney(20, 120)
    voxel = 2.0 / 20
    mapping = br.match_grains(truth, found, 0.5)
    assert np.all(mapping >= 0) and len(found) == len(truth)
    order = np.argsort(mapping)  # found grains in the truth's numbering
    centre_error = np.sqrt(np.mean(np.sum((found.centres[order] - truth.centres) ** 2, axis=1)))
    radius_error = np.sqrt(np.mean((found.radii[order] - truth.radii) ** 2))
    for tol in (0.005, 0.02, 0.05):
        # A single grain moved by the rms error (not every grain at once, as the segmentation
        # moves them): the mildest probe, so that the fewest bridges are excused.
        marginal = _marginal_grains(truth, tol, centre_error, radius_error)
        true_bridges = _bridges(truth, tol, np.arange(len(truth)))
        found_bridges = _bridges(found, tol, mapping)
        robust = {members: base for members, base in true_bridges.items()
                  if not marginal[list(members | base)].any()}
        changed = {members: base for members, base in found_bridges.items()
                   if true_bridges.get(members) != base}
        print(f"tol {tol}: {len(robust)} of {len(true_bridges)} true bridges decided beyond "
              f"the error ({centre_error / voxel:.3f} voxel rms), {marginal.sum()} marginal "
              f"grains, {len(changed)} bridges added or changed by the segmentation")
        # the check must cover most bridges to say anything about the segmentation
        assert 2 * len(robust) >= len(true_bridges)
        assert all(found_bridges.get(members) == base for members, base in robust.items())
        assert all(marginal[list(members | base)].any() for members, base in changed.items())
