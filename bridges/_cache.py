"""Cache keys: digests of parameters, versions and the source of the code that computes a
result, so that a cached result is served only to the code that would compute it again."""

from __future__ import annotations

import ast
import functools
import hashlib
import importlib.util
import json
import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from bridges._packing_io import check_archive
from bridges._version import __version__

__all__ = ["CACHE_FORMAT", "Store", "digest", "source_digest", "versions"]

# Bump when the layout of cached files changes: old entries are then never read.
CACHE_FORMAT = 1


def _module_file(name: str) -> Path | None:
    """The source file of module ``name``, None when there is no such module."""
    try:
        spec = importlib.util.find_spec(name)
    except ModuleNotFoundError:  # a name inside a module, not a submodule
        return None
    return Path(spec.origin) if spec is not None and spec.origin else None


def _imported_sources(names: Sequence[str]) -> list[Path]:
    """Files of the given ``bridges`` modules and of every ``bridges`` module they import,
    transitively (read from their source, so the digest follows the code wherever it moves).
    """
    seen: dict[str, Path] = {}
    todo = list(names)
    while todo:
        name = todo.pop()
        if name in seen or (path := _module_file(name)) is None:
            continue
        seen[name] = path
        for module, aliases in _bridges_imports(path.read_text(encoding="utf-8")):
            if aliases is None:
                todo.append(module)
            else:
                for alias in aliases:
                    # `from bridges.x import y`: y is a module or a name of bridges.x
                    child = f"{module}.{alias}"
                    todo.append(child if _module_file(child) else module)
    return sorted(set(seen.values()))


@functools.cache
def _bridges_imports(source: str) -> tuple[tuple[str, tuple[str, ...] | None], ...]:
    """The ``bridges`` imports in a module's ``source``, in the order of the syntax tree's
    walk: ``(name, None)`` for ``import bridges.x``, ``(module, names)`` for ``from
    bridges.x import names``. Cached by the source text itself, so that a digest parses each
    module once per process and an edited module anew."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found += [(a.name, None) for a in node.names if a.name.startswith("bridges.")]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module \
                and node.module.split(".")[0] == "bridges":
            found.append((node.module, tuple(alias.name for alias in node.names)))
    return tuple(found)


def source_digest(objects: Sequence) -> str:
    """Digest of the source of the modules defining ``objects`` and of what they import."""
    digest = hashlib.sha256()
    for path in _imported_sources([obj.__module__ for obj in objects]):
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def digest(fields_: dict) -> str:
    text = json.dumps(fields_, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def versions() -> dict:
    # numpy is part of the key: random streams are only stable within one numpy version
    return {"format": CACHE_FORMAT, "bridges": __version__, "numpy": np.__version__}


class Store:
    """Cache files ``<dir>/<kind>/<key>.npz``, or nothing when there is no directory."""

    def __init__(self, directory: Path | None):
        self.directory = directory

    def path(self, kind: str, key: str) -> Path | None:
        return None if self.directory is None else self.directory / kind / f"{key}.npz"

    def has(self, kind: str, key: str) -> bool:
        """Whether the entry is stored; a damaged one is named in a warning and recomputed
        (its archive's directory and array headers are read, not its data)."""
        path = self.path(kind, key)
        if path is None or not path.is_file():
            return False
        try:
            check_archive(path, require_zip=True)
        except (ValueError, OSError) as error:
            warnings.warn(f"damaged cache entry {path} ({error}): it is recomputed",
                          UserWarning, stacklevel=2)
            return False
        return True

    def prepare(self, kind: str) -> None:
        if self.directory is not None:
            (self.directory / kind).mkdir(parents=True, exist_ok=True)
