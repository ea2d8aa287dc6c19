"""Engines for the tests: the kernels compiled, uncompiled (``engine="python"``), or replaced by
their references (:mod:`bridges._reference`) for one test. Not collected by pytest (no
``test_`` prefix); its fixtures are loaded by conftest.py."""

from __future__ import annotations

import pytest


def bind_references(monkeypatch, kernels, reference, names) -> None:
    """Bind the ``names`` of the kernel module ``kernels`` to the functions of the same names
    in its ``reference`` (a module of :mod:`bridges._reference`), for one test: the library
    then runs the oracles, through its own plumbing, where it would run the kernels."""
    for name in names:
        monkeypatch.setattr(kernels, name, getattr(reference, name))


@pytest.fixture
def bridge_references(monkeypatch):
    """The bridge kernels (supports and descriptors) replaced by their references."""
    from bridges import _bridge_kernels
    from bridges._reference import bridges as reference

    bind_references(monkeypatch, _bridge_kernels, reference,
                    ("stabilising_triplets", "bridge_descriptors"))


@pytest.fixture(params=["numba", "python", "reference"])
def bridge_engine(request):
    """The engine of a bridge-finding call: the compiled kernels, the same uncompiled, or the
    compiled kernels' names bound to the references (then named "numba")."""
    if request.param == "reference":
        request.getfixturevalue("bridge_references")
        return "numba"
    return request.param


@pytest.fixture
def imaging_references(monkeypatch):
    """The imaging kernels (distance map, reconstruction, watershed, moments, edge fit)
    replaced by their references: scipy's and scikit-image's, the NumPy edge fit."""
    from bridges._reference import imaging as reference
    from bridges.imaging import _fit_kernels, _morphology_kernels

    bind_references(monkeypatch, _morphology_kernels, reference,
                    ("distance_to_void", "reconstruct_dilation", "watershed", "label_moments"))
    bind_references(monkeypatch, _fit_kernels, reference,
                    ("shell_points", "neighbour_occupancy", "fit_sphere", "add_blurred_ball"))
