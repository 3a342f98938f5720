"""Loads the hot loop's compiled modules (``python -m native.build``) in place of their sources.

The build copies this file into the virtual environment's site-packages as ``trirotor_native`` with
a ``.pth`` line that calls ``install()`` at every interpreter start, so the simulator, the autopilot,
the tests and the benchmarks all get the extensions without importing anything of this project's.

The sources stay the program. An extension is used only while every compiled source is byte for
byte the one it was built from (sha256 in the manifest, checked once, on the first import of a
compiled module): after an edit the whole set falls back to pure Python (all or nothing, because
compiled modules call each other directly, past the import system) and one line on stderr says so
until ``make native`` builds again. ``TRI_NATIVE=0`` in the environment runs pure Python throughout.
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import os
import sys
from importlib.machinery import ModuleSpec
from types import ModuleType
from typing import Any

ENV = "TRI_NATIVE"


def manifest_path() -> str:
    return os.path.join(sys.prefix, "native", "manifest.json")


def _digest(path: str) -> str | None:
    try:
        with open(path, "rb") as f:
            return hashlib.sha256(f.read()).hexdigest()
    except OSError:
        return None


class NativeFinder:
    """A meta-path finder for the manifest's module names; None (the usual search) for every other."""

    trirotor_native = True  # found by this mark: the build's copy and native/loader.py are two classes

    def __init__(self, path: str) -> None:
        self.path = path
        self._extensions: dict[str, str] | None = None  # read on the first import of all
        self._sources: dict[str, str] = {}
        self._checked = False
        self.stale: list[str] = []  # the compiled sources that changed since the build
        self.reason = "not built"

    def _read(self) -> dict[str, str]:
        try:
            with open(self.path) as f:
                manifest: dict[str, Any] = json.load(f)
            self._sources = dict(manifest["sources"])
            self.reason = ""
            return {name: os.path.join(os.path.dirname(self.path), rel)
                    for name, rel in manifest["extensions"].items()}
        except (OSError, ValueError, KeyError, TypeError):
            return {}

    def _check(self) -> None:
        self._checked = True
        self.stale = sorted(src for src, sha in self._sources.items() if _digest(src) != sha)
        if self.stale:
            self.reason = "sources changed since the build"
            assert self._extensions is not None
            self._extensions.clear()
            more = f" and {len(self.stale) - 1} more" if len(self.stale) > 1 else ""
            sys.stderr.write(f"trirotor-sil: {self.stale[0]}{more} changed since the compiled modules were built: "
                             "running pure Python (make native builds them again)\n")

    def find_spec(self, fullname: str, path: Any = None, target: ModuleType | None = None) -> ModuleSpec | None:
        if self._extensions is None:
            self._extensions = self._read()
        if fullname not in self._extensions:
            return None
        if not self._checked:
            self._check()
            if fullname not in self._extensions:
                return None
        return importlib.util.spec_from_file_location(fullname, self._extensions[fullname])

    def active(self) -> dict[str, str]:
        """The compiled modules in use (name -> extension file); empty when running pure Python."""
        if self._extensions is None:
            self._extensions = self._read()
        if self._extensions and not self._checked:
            self._check()
        return dict(self._extensions)


def installed_finder() -> Any:
    """The finder install() put on sys.meta_path, or None."""
    return next((f for f in sys.meta_path if getattr(f, "trirotor_native", False)), None)


def install(path: str | None = None) -> NativeFinder | None:
    """Put the finder first on sys.meta_path (once); None, and pure Python, under TRI_NATIVE=0."""
    if os.environ.get(ENV, "1") == "0":
        return None
    found = installed_finder()
    if found is not None:
        return found
    finder = NativeFinder(path or manifest_path())
    sys.meta_path.insert(0, finder)
    return finder


def status() -> str:
    """One line for people: which hot loop this interpreter runs."""
    if os.environ.get(ENV, "1") == "0":
        return f"pure Python ({ENV}=0)"
    finder = installed_finder()
    if finder is None:
        return "pure Python (compiled modules not installed)"
    used = finder.active()
    if not used:
        return f"pure Python ({finder.reason})"
    return f"compiled ({sum(not n.endswith('__mypyc') for n in used)} modules)"
