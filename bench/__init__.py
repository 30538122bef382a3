"""adcs-bench: hardware-in-the-loop ground test bench for nanosatellite attitude sensors."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("adcs-bench")
except PackageNotFoundError:  # running from a source tree that was not installed
    __version__ = "0.0.0+source"
