"""The installed package version."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("rockslide")
except PackageNotFoundError:  # running from a source tree
    __version__ = "0.0.0"
