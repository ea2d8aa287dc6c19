"""Shared helpers of the benchmarks: machine description and timing."""

from __future__ import annotations

import os
import platform
import subprocess
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import scipy


def machine() -> str:
    """One line naming the machine and the versions that matter for timings."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as handle:
            for line in handle:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    memory = ""
    if hasattr(os, "sysconf") and "SC_PHYS_PAGES" in os.sysconf_names:
        memory = f", {os.sysconf('SC_PHYS_PAGES') * os.sysconf('SC_PAGE_SIZE') / 2**30:.0f} GiB"
    system = f"{platform.system()} {platform.release()}"
    versions = (f"Python {platform.python_version()}, numpy {np.__version__}, "
                f"scipy {scipy.__version__}")
    return f"{cpu}, {os.cpu_count()} cores{memory}; {system}; {versions}"


def _relative(argument: str) -> str:
    """A path argument relative to the working directory, when it lies below it."""
    try:
        return str(Path(argument).resolve().relative_to(Path.cwd()))
    except ValueError:
        return argument


def header(title: str) -> str:
    return "\n".join([
        f"== {title}",
        f"command: {' '.join(['python', *map(_relative, sys.argv)])}",
        f"machine: {machine()}",
        f"date:    {datetime.now(UTC).isoformat(timespec='seconds')}",
    ])


def best_time(function, repeats: int) -> float:
    """Smallest wall time of ``repeats`` calls, in seconds (the least disturbed run)."""
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        best = min(best, time.perf_counter() - start)
    return best


def source_tree(revision: str, root: Path, cache: Path) -> Path | None:
    """A directory holding the package ``bridges`` of git ``revision`` of the checkout at
    ``root``, exported once into ``cache/<commit>`` (put it first on PYTHONPATH to run it);
    None without git or the revision."""
    try:
        commit = subprocess.run(["git", "rev-parse", "--verify", f"{revision}^{{commit}}"],
                                cwd=root, capture_output=True, text=True,
                                check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None
    tree = cache / commit
    if (tree / "bridges" / "__init__.py").is_file():
        return tree
    archive = subprocess.run(["git", "archive", commit, "bridges"], cwd=root,
                             capture_output=True, check=True).stdout
    partial = cache / f"{commit}.partial"
    partial.mkdir(parents=True, exist_ok=True)
    subprocess.run(["tar", "-x", "-C", str(partial)], input=archive, check=True)
    partial.rename(tree)
    return tree
