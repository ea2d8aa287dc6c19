"""Imaging: partial-volume accuracy against time, render throughput, and segmentation beside
the plain scikit-image recipe, on the same synthetic scans of Finney's packing.

Scans: Finney's 176 measured ball bearings (diameter 2 units) in a cube about the packing's
middle (outer grains cut by the faces), blur sigma 1 voxel, Gaussian noise 8 % of the
contrast, drift 0.1 of the contrast along z, supersampled partial volume (4^3).

The plain recipe is the scikit-image documentation's: Otsu threshold, Euclidean distance
transform, ``peak_local_max`` with a fixed ``min_distance`` (7 voxels), watershed of the
negated distance map, label centroids, radius of the ball of the label's voxel count.
Accuracy is scored by ``bridges.imaging.compare`` (interior grains: wholly inside the scan;
contacts at 2 % gap tolerance among interior grains). Segmentation times are the best of 3
wall-clock runs after an untimed one (so no line pays for loading the numba kernels), each
also as a multiple of the plain recipe's on the same scan (the targets: the edge fit
at most 5x, ``refine="centroid"`` at most 1.5x). Peak memory is the tracemalloc peak of the
call (numpy and scikit-image allocations), measured in a separate run from the timing.

    python benchmarks/bench_imaging.py
"""

from __future__ import annotations

import time
import tracemalloc

import numpy as np

import bridges as br
from bridges.imaging import (
    Blur,
    Drift,
    GaussianNoise,
    PartialVolume,
    Scene,
    _occupancy,
    compare,
)
from bridges.paper.accuracy import plain_watershed

if __package__ in (None, ""):
    from common import best_time, header
else:
    from .common import best_time, header

PLAIN_MIN_DISTANCE = 7
# Segmentation timings: the best of this many runs (wall time, after one untimed run).
SEGMENT_REPEATS = 3
SCANS = ((10, 56), (20, 120))  # (voxels per diameter, cube edge in voxels)


def finney_scene(voxels_per_diameter: int, size: int) -> Scene:
    h = 2.0 / voxels_per_diameter
    return Scene(voxel_size=h, shape=(size,) * 3, origin=(-(size - 1) / 2 * h,) * 3,
                 effects=[PartialVolume("supersampled", 4), Blur(1.0),
                          GaussianNoise(0.08, seed=1), Drift(0.1)])


def peak_mib(function) -> float:
    tracemalloc.start()
    function()
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return peak / 2**20


def partial_volume_table() -> list[str]:
    """Per-voxel error of each partial-volume model against the exact one, and its time."""
    rng = np.random.default_rng(3)
    radius, shape = 10.0, (25, 25, 25)
    cases = []
    for _ in range(4):
        centre = np.full(3, 12.0) + rng.uniform(-0.5, 0.5, 3)
        _, grid = _occupancy.voxel_box(centre, radius, shape)
        cases.append(grid)
    start = time.perf_counter()
    exact = [_occupancy.exact_fraction(grid, radius) for grid in cases]
    exact_seconds = (time.perf_counter() - start) / len(cases)
    models = [("analytic", lambda g: _occupancy.analytic_fraction(g, radius))]
    models += [(f"supersampled {n}^3", lambda g, n=n: _occupancy.supersampled_fraction(
        g, radius, n)) for n in (2, 4, 8)]
    rows = [f"{'model':<18} {'ms/grain':>9} {'rms error':>10} {'max error':>10} "
            f"{'volume error':>13}"]
    rows.append(f"{'exact':<18} {1e3 * exact_seconds:>9.1f} {0:>10.2e} {0:>10.2e} {0:>13.1e}")
    for name, model in models:
        seconds = best_time(lambda model=model: [model(g) for g in cases], 3) / len(cases)
        diffs = np.concatenate([(model(g) - e).ravel() for g, e in zip(cases, exact,
                                                                       strict=True)])
        boundary = np.concatenate([((e > 0) & (e < 1)).ravel() for e in exact])
        volume = np.mean([model(g).sum() / e.sum() - 1 for g, e in zip(cases, exact,
                                                                        strict=True)])
        rows.append(f"{name:<18} {1e3 * seconds:>9.2f} "
                    f"{np.sqrt(np.mean(diffs[boundary] ** 2)):>10.2e} "
                    f"{np.abs(diffs).max():>10.2e} {volume:>13.1e}")
    return rows


def main() -> None:
    print(header("imaging: partial volume, render, segment (Finney's 176 grains)"))
    print()
    print("Partial volume of one grain of radius 10 voxels, 4 sub-voxel offsets; errors per")
    print("boundary voxel against the exact voxel-sphere volume (fraction of a voxel):")
    print("\n".join(partial_volume_table()))

    finney = br.datasets.finney()
    print()
    print(f"{'step':<34} {'scan':>9} {'seconds':>8} {'x plain':>7} {'Mvox/s':>7} "
          f"{'peak MiB':>9} {'found':>8} {'interior':>9} {'rms vox':>8} {'r bias':>7} "
          f"{'F1':>6} {'adj':>5}")
    for vpd, size in SCANS:
        scene = finney_scene(vpd, size)
        h, origin = scene.voxel_size, scene.origin
        voxels = size**3
        label = f"{vpd}/d {size}^3"
        seconds = best_time(lambda scene=scene: br.render(finney, scene), 3)
        memory = peak_mib(lambda scene=scene: br.render(finney, scene))
        print(f"{'render (scan effects)':<34} {label:>9} {seconds:>8.2f} "
              f"{voxels / seconds / 1e6:>7.2f} {memory:>9.0f}")
        volume = br.render(finney, scene)
        methods = [
            ("bridges.segment (edge fit)", lambda v=volume, h=h, o=origin: br.segment_grains(
                v, h, origin=o), False),
            ("bridges.segment refine=centroid", lambda v=volume, h=h, o=origin:
                br.segment_grains(v, h, origin=o, refine="centroid"), False),
            ("  same, calibrated contact rule", None, True),
            (f"plain skimage (min_distance={PLAIN_MIN_DISTANCE})",
             lambda v=volume, h=h, o=origin: plain_watershed(v, h, o, PLAIN_MIN_DISTANCE),
             False),
        ]
        # Best of SEGMENT_REPEATS runs each (the kernels loaded before), plain recipe first:
        # every line then gives its time as a multiple of the recipe's.
        methods = [methods[-1], *methods[:-1]]
        plain_seconds, result = None, None
        for name, run, calibrate in methods:
            if run is None:  # the previous result, scored differently
                score = compare(finney, result, tol=0.02, calibrate=calibrate)
                print(f"{name:<34} {label:>9} {'':>8} {'':>7} {'':>7} {'':>9} {'':>8} {'':>9} "
                      f"{'':>8} {'':>7} {score.contacts[2]:>6.3f}")
                continue
            result = run()
            seconds = best_time(run, SEGMENT_REPEATS)
            plain_seconds = plain_seconds or seconds
            memory = peak_mib(run)
            score = compare(finney, result, tol=0.02)
            print(f"{name:<34} {label:>9} {seconds:>8.2f} {seconds / plain_seconds:>6.2f}x "
                  f"{voxels / seconds / 1e6:>7.2f} "
                  f"{memory:>9.0f} {score.recovered:>4}/{score.n_true:<3} "
                  f"{score.recovered_interior:>4}/{score.n_interior:<4} {score.centre_rms:>8.3f} "
                  f"{score.radius_bias:>7.3f} {score.contacts[2]:>6.3f} "
                  f"{score.n_adjacent / max(score.n_true_contacts, 1):>5.2f}")
    print()
    print("found: true grains with centre inside the scan matched one-to-one; interior: wholly")
    print("inside; rms vox / r bias: centre error and mean radius error of interior grains, in")
    print("voxels; F1: contacts of the found spheres at 2 % gap against the truth's; adj: label-")
    print("adjacency pairs per true contact (over-count). spam and PoreSpy are not compared")
    print("(not installed here; the package never imports them).")


if __name__ == "__main__":
    main()
