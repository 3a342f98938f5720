"""Name -> class registries for the pluggable stages, so the airframe file picks them.

A new controller is a new module that decorates its class with ``@CONTROLLERS.register("name")``
and is imported in ``autopilot/stages.py``; the loop never changes.
"""

from __future__ import annotations

from collections.abc import Callable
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

    def create(self, name: str, *args: Any, **kwargs: Any) -> T:
        try:
            factory = self._factories[name]
        except KeyError:
            raise ValueError(f"unknown {self.family} {name!r}; known: {', '.join(self.names())}") from None
        return factory(*args, **kwargs)


CONTROLLERS: Registry[Any] = Registry("controller")
ALLOCATORS: Registry[Any] = Registry("allocator")
OBSERVERS: Registry[Any] = Registry("observer")
ESTIMATORS: Registry[Any] = Registry("estimator")
