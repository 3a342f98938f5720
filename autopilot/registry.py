"""Name -> class registries for the pluggable stages, so the airframe file picks them.

A new controller is a new module that registers its class, ``CONTROLLERS.register("name")(Class)``
after the class or ``@CONTROLLERS.register("name")`` as its decorator, and is imported in
``autopilot/stages.py``; the loop never changes. The built-in stages register after the class: mypyc
compiles a decorated class to a slower non-native one (native/build.py compiles them).

A user's plug-in needs no edit of the package: the airframe file names it as ``"FILE.py:Class"``
(a path relative to the airframe file) or ``"package.module:Class"``; the registry imports it on
first use and registers the class under that name (examples/controller_template.py).
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, Generic, TypeVar

T = TypeVar("T")


class Registry(Generic[T]):
    def __init__(self, family: str) -> None:
        self.family = family
        self._factories: dict[str, Callable[..., T]] = {}

    def register(self, name: str) -> Callable[[Callable[..., T]], Callable[..., T]]:
        def deco(factory: Callable[..., T]) -> Callable[..., T]:
            if name in self._factories:
                raise ValueError(f"{self.family} {name!r} registered twice")
            self._factories[name] = factory
            return factory

        return deco

    def names(self) -> list[str]:
        return sorted(self._factories)

    def factory(self, name: str) -> Callable[..., T] | None:
        """The class registered under name (None: none), to read its class attributes."""
        return self._factories.get(name)

    def create(self, name: str, *args: Any, **kwargs: Any) -> T:
        factory = self._factories.get(name)
        if factory is None and ":" in name:
            base = getattr(args[0], "source", None) if args else None  # the airframe: plug-in paths are relative to it
            factory = self._factories[name] = load_plugin(name, Path(base).parent if base else Path.cwd())
        if factory is None:
            raise ValueError(f"unknown {self.family} {name!r}; known: {', '.join(self.names())}")
        return factory(*args, **kwargs)


def load_plugin(spec: str, base_dir: Path) -> Callable[..., Any]:
    """The class a plug-in spec names: "FILE.py:Class" (relative to base_dir) or "package.module:Class"."""
    where, _, cls_name = spec.rpartition(":")
    if not where or not cls_name.isidentifier():
        raise ValueError(f"plug-in {spec!r}: expected 'FILE.py:Class' or 'package.module:Class'")
    try:
        if where.endswith(".py"):
            path = (base_dir / where).resolve()
            module_spec = importlib.util.spec_from_file_location(f"tri_plugin_{path.stem}", path)
            if module_spec is None or module_spec.loader is None or not path.exists():
                raise ValueError(f"plug-in {spec!r}: no file {path}")
            module = importlib.util.module_from_spec(module_spec)
            sys.modules[module_spec.name] = module
            module_spec.loader.exec_module(module)
        else:
            module = importlib.import_module(where)
    except ImportError as e:
        raise ValueError(f"plug-in {spec!r}: cannot import it: {e}") from e
    cls = getattr(module, cls_name, None)
    if not callable(cls):
        raise ValueError(f"plug-in {spec!r}: {where} has no class {cls_name}")
    return cls


CONTROLLERS: Registry[Any] = Registry("controller")
ALLOCATORS: Registry[Any] = Registry("allocator")
OBSERVERS: Registry[Any] = Registry("observer")
ESTIMATORS: Registry[Any] = Registry("estimator")
