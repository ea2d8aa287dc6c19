"""Scoring a segmentation against the packing it was rendered from."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bridges._compare import match_grains
from bridges._contacts import contacts as _contacts
from bridges._packing import Packing
from bridges.imaging._segment import Segmentation

__all__ = ["Comparison", "compare", "pair_scores"]


@dataclass(frozen=True)
class Comparison:
    """How well a segmentation recovers a known packing (see :func:`compare`).

    Lengths are in voxels. "Interior" grains are true grains wholly inside the volume.

    Attributes
    ----------
    n_true, n_interior, n_found : int
        True grains with their centre inside the volume, interior true grains, grains found.
    recovered, recovered_interior : int
        True grains (with centre inside / interior) matched one-to-one by a found grain.
    extra : int
        Found grains not cut by a face and matched to no true grain (spurious grains).
    extra_cut : int
        Found grains cut by a face and matched to no true grain: caps placed more than half a
        radius from the true centre, which lies outside the volume.
    centre_rms, centre_max : float
        RMS and largest centre error over matched interior grains.
    radius_bias, radius_sd : float
        Mean and standard deviation of found minus true radius over matched interior grains.
    contacts : tuple (precision, recall, f1)
        Contacts of the fitted spheres against true contacts, among matched interior grains.
    adjacency : tuple (precision, recall, f1)
        Label adjacency against true contacts, on the same grains.
    n_true_contacts, n_found_contacts, n_adjacent : int
        Pair counts behind those scores.
    """

    n_true: int
    n_interior: int
    n_found: int
    recovered: int
    recovered_interior: int
    extra: int
    extra_cut: int
    centre_rms: float
    centre_max: float
    radius_bias: float
    radius_sd: float
    contacts: tuple[float, float, float]
    adjacency: tuple[float, float, float]
    n_true_contacts: int
    n_found_contacts: int
    n_adjacent: int


def pair_scores(truth: np.ndarray, found: np.ndarray) -> tuple[float, float, float]:
    """Precision, recall and F1 of a set of pairs (M, 2) against the true pairs (K, 2)."""
    true_set = {tuple(sorted(p)) for p in np.asarray(truth).tolist()}
    found_set = {tuple(sorted(p)) for p in np.asarray(found).tolist()}
    hits = len(true_set & found_set)
    precision = hits / len(found_set) if found_set else 1.0
    recall = hits / len(true_set) if true_set else 1.0
    f1 = 2 * precision * recall / (precision + recall) if precision + recall else 0.0
    return precision, recall, f1


def compare(truth: Packing, segmentation: Segmentation, *, tol: float,
            calibrate: bool = False) -> Comparison:
    """Score ``segmentation`` against the packing ``truth`` it was rendered from.

    True and found grains are matched one-to-one by :func:`bridges.match_grains`: a pair
    matches when each is the other's nearest, less than half the mean true radius apart.
    Contacts are scored at the relative gap tolerance ``tol`` on both sides, over pairs of
    matched interior grains.

    Parameters
    ----------
    truth : Packing
    segmentation : Segmentation
    tol : float
        Gap tolerance of :func:`bridges.contacts`, for the true and the found contacts.
    calibrate : bool
        Found contacts by the calibrated rule (:meth:`Segmentation.contacts`).

    Returns
    -------
    Comparison
    """
    h = segmentation.voxel_size
    shape = np.array(segmentation.labels.shape[::-1], dtype=float)
    lo = segmentation.origin - 0.5 * h
    hi = segmentation.origin + (shape - 0.5) * h
    centres, radii = truth.centres, truth.radii
    visible = np.all((centres > lo) & (centres < hi), axis=1)
    interior = np.all((centres - radii[:, None] > lo) & (centres + radii[:, None] < hi), axis=1)

    found = segmentation.packing
    to_truth = (match_grains(truth, found, 0.5 * radii.mean()) if len(truth)
                else np.full(len(found), -1))
    match = np.full(len(truth), -1)
    match[to_truth[to_truth >= 0]] = np.flatnonzero(to_truth >= 0)
    matched = match >= 0
    inner = np.flatnonzero(interior & matched)
    error = (found.centres[match[inner]] - centres[inner]) / h if len(inner) else np.zeros((0, 3))
    error_norm = np.linalg.norm(error, axis=1)
    radius_error = (found.radii[match[inner]] - radii[inner]) / h if len(inner) else np.zeros(0)

    keep = np.zeros(len(truth), dtype=bool)
    keep[inner] = True

    def restricted(pairs, mapping):
        pairs = mapping[pairs] if len(pairs) else np.zeros((0, 2), dtype=int)
        pairs = pairs[np.all(pairs >= 0, axis=1)]
        return pairs[keep[pairs[:, 0]] & keep[pairs[:, 1]]]

    identity = np.arange(len(truth))
    true_pairs = restricted(_contacts(truth, tol=tol), identity)
    found_pairs = restricted(segmentation.contacts(tol=tol, calibrate=calibrate), to_truth)
    adjacent = restricted(segmentation.label_adjacency(), to_truth)
    return Comparison(
        n_true=int(visible.sum()), n_interior=int(interior.sum()), n_found=len(found),
        recovered=int(np.sum(matched & visible)), recovered_interior=len(inner),
        extra=int(np.sum((to_truth < 0) & ~segmentation.cut)),
        extra_cut=int(np.sum((to_truth < 0) & segmentation.cut)),
        centre_rms=float(np.sqrt(np.mean(error_norm**2))) if len(inner) else float("nan"),
        centre_max=float(error_norm.max()) if len(inner) else float("nan"),
        radius_bias=float(radius_error.mean()) if len(inner) else float("nan"),
        radius_sd=float(radius_error.std()) if len(inner) else float("nan"),
        contacts=pair_scores(true_pairs, found_pairs),
        adjacency=pair_scores(true_pairs, adjacent),
        n_true_contacts=len(true_pairs), n_found_contacts=len(found_pairs),
        n_adjacent=len(adjacent),
    )
