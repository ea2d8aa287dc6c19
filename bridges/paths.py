"""Absolute paths to the package data and to generated outputs.

Notebooks, papermill, nbconvert and the CLI run with different working directories, so every
path is absolute. Outputs go under the project root: the checkout holding ``pyproject.toml``
for a development install, overridable with the ``BRIDGES_ROOT`` environment variable
(otherwise the current directory, for an installed package).
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["BUILD", "CACHE", "DATA", "FIGURES", "REPORTS", "ROOT"]

PACKAGE = Path(__file__).resolve().parent
DATA = PACKAGE / "data"


def _project_root() -> Path:
    override = os.environ.get("BRIDGES_ROOT")
    if override:
        return Path(override).resolve()
    if (PACKAGE.parent / "pyproject.toml").is_file():
        return PACKAGE.parent
    return Path.cwd().resolve()


ROOT = _project_root()
BUILD = ROOT / "build"
CACHE = ROOT / "build" / "cache"
FIGURES = ROOT / "figures"
REPORTS = ROOT / "reports"

