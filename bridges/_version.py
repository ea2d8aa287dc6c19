"""The installed package's version (also part of every cache key)."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("bridges")
except PackageNotFoundError:  # running from a source tree that was never installed
    __version__ = "0.0.0+unknown"
