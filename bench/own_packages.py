"""Whether the top-level packages ``drivers``, ``fixtures`` and ``procedures`` that Python finds are the bench's.

The project's layout puts four top-level import packages side by side
(``bench``, ``drivers``, ``fixtures``, ``procedures``). Another distribution
may install one of those names too: the PyPI ``fixtures`` testing package (a
dependency of testtools and many test suites) does. Python then imports the
first it finds, and the bench fails later with an ImportError nobody can read.
So the console script checks before anything else is loaded, and says in one
sentence what is wrong and what to do: a virtual environment of the bench's
own. Only the standard library is imported here (the stop signals are still
blocked, see :mod:`bench.entry`).
"""

from __future__ import annotations

import importlib
import importlib.util
from pathlib import Path

HOME = Path(__file__).resolve().parent.parent  # the folder bench/ sits in: its siblings must be there too
# A name each of our packages defines, for an install where another distribution wrote over our folder
# (drivers and procedures are checked by where they are only: importing procedures loads the registry)
MARKERS = {"drivers": None, "fixtures": "PROFILES_DIR", "procedures": None}
REMEDY = ("give the bench a virtual environment of its own (python3 -m venv FOLDER, then install adcs-bench with "
          "FOLDER/bin/pip), where no other distribution installs a top-level package of that name")


def foreign_package() -> str | None:
    """The sentence naming the first of our package names that Python resolves to another distribution's
    package, or None when all three are the bench's."""
    for name, marker in MARKERS.items():
        try:
            spec = importlib.util.find_spec(name)
        except (ImportError, ValueError):
            spec = None
        origin = Path(spec.origin).resolve() if spec is not None and spec.origin else None
        if origin is None:
            return f"the bench's package '{name}' cannot be found: reinstall adcs-bench, or {REMEDY}"
        if origin.parent.parent != HOME:
            return _shadowed(name, origin)
        if not _has_marker(name, marker):
            return _foreign(name, origin)
    return None


def _foreign(name: str, origin: Path) -> str:
    return (f"the Python package '{name}' found first is not the bench's but another distribution's "
            f"({origin}; the PyPI 'fixtures' testing package is one): {REMEDY}")


def _shadowed(name: str, origin: Path) -> str:
    """Why another ``name`` comes first, and the remedy that works: a new virtual environment helps only
    against an installed distribution, not against a plain folder on the path (``python -m`` puts the current
    folder first; PYTHONPATH puts its folders before site-packages)."""
    folder = origin.parent
    if folder.parent == Path.cwd().resolve():
        return (f"a folder named '{name}' in the current folder ({folder}) shadows the bench's package of that "
                "name (python -m puts the current folder first on Python's path): run the `bench` script "
                "instead, or change to another folder")
    if not {"site-packages", "dist-packages"} & set(folder.parts):
        return (f"a folder named '{name}' ({folder}) comes before the bench's package of that name on Python's "
                "path (PYTHONPATH puts its folders first): take that folder's parent off PYTHONPATH")
    return _foreign(name, origin)


def _has_marker(name: str, marker: str | None) -> bool:
    """Our package defines ``marker`` (importing our fixtures package costs nothing: it imports only pathlib)."""
    if marker is None:
        return True
    try:
        return hasattr(importlib.import_module(name), marker)
    except Exception:  # another distribution's package failing to import: not ours either
        return False
