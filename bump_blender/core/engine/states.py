"""What the compiled scene knows at one time: each instance's lists and visibility and the
camera's parameters, and the interface :func:`.flatten.flatten` reads them through (the
compiled scene implements it; flatten does not import it)."""

from __future__ import annotations

import contextlib
import gc
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Protocol

from ..limits import Limits
from ..ufo import model as m
from ..ufo.model import Transform
from .scope import Scope


@contextlib.contextmanager
def collector_paused() -> Iterator[None]:
    """The cyclic garbage collector waits for the block: compiling a scene and flattening a
    frame make objects by the hundred thousand that all stay alive, and each of the
    collector's passes over them would find nothing (the parser pauses it alike)."""
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was_enabled:
            gc.enable()


@dataclass
class InstanceState:
    """An instance's (or array's) transformation lists and visibility at one time."""

    transforms: list[Transform]
    increment: list[Transform]  # arrays: the increment list, motions appended (semantics §14)
    visible: bool


@dataclass
class CameraState:
    """The camera's parameters at one time (None where neither file nor motion gives one)."""

    eye: tuple[float, float, float] | None = None  # -ep
    center: tuple[float, float, float] | None = None  # -vc
    up: tuple[float, float, float] | None = None  # -ud
    view_angle: tuple[float, ...] | None = None  # -va
    options: dict[str, tuple[float, ...]] = field(default_factory=dict)  # everything else
    name: str | None = None
    node: m.Camera | None = None


@dataclass
class State:
    T: float
    instances: dict[m.Instance, InstanceState]
    camera: CameraState | None


class TimedScene(Protocol):
    """A scene that can say its state at any time (:class:`.compiled_scene.CompiledScene`)."""

    limits: Limits
    root: Scope

    def camera_state(self, T: float) -> CameraState | None: ...

    def instance_state(self, inst: m.Instance, T: float) -> InstanceState: ...

    def def_scope(self, d: m.Definition) -> Scope: ...

    def scope_at(self, sc: Scope, defn: m.Definition | None, T: float) -> Scope: ...

    def realize_all(self, T: float) -> None: ...
