"""adcs-bench: hardware-in-the-loop ground test bench for nanosatellite attitude sensors."""

from functools import cache


def __getattr__(name: str) -> str:
    """``bench.__version__``, looked up when first asked for.

    importlib.metadata pulls in email, urllib and more (tens of ms): imported
    here, it would run before :mod:`bench.entry` can take charge of Ctrl-C,
    so a Ctrl-C then would print a traceback. Deferred on purpose.
    """
    if name != "__version__":
        raise AttributeError(f"module 'bench' has no attribute {name!r}")
    return _installed_version()


@cache
def _installed_version() -> str:
    from importlib.metadata import PackageNotFoundError, version  # deferred: see __getattr__

    try:
        return version("adcs-bench")
    except PackageNotFoundError:  # running from a source tree that was not installed
        return "0.0.0+source"
