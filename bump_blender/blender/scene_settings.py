"""The scene's own settings an import may change (semantics §23), each only when its option is
on and each through the transaction, so a failed import puts it back: the World colour from
the files' ambient lights, the active camera, the frame range and current frame, and the frame
rate (only when the user chose one: semantics §24)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol

import bpy

from ..core.plan.import_plan import FilePlan
from ..core.plan.options import ImportOptions
from .lights_camera import ambient_rgb


class Setter(Protocol):
    def set(self, owner: Any, attr: str, value: Any) -> None: ...


def set_world(tx: Setter, scene: bpy.types.Scene, plans: Sequence[FilePlan]) -> None:
    """The World colour: the sum of every file's ambient lights (none: left alone)."""
    total: tuple[float, ...] | None = None
    for fp in plans:
        rgb = ambient_rgb(fp.frame.lights)
        if rgb is not None:
            total = rgb if total is None else tuple(a + b for a, b in zip(total, rgb,
                                                                          strict=True))
    if total is None:
        return
    world = scene.world
    if world is None or world.library is not None:
        world = bpy.data.worlds.new("UG world")
        tx.set(scene, "world", world)
    tx.set(world, "color", total)
    if world.node_tree is None:
        tx.set(world, "use_nodes", True)
    bg = next((n for n in world.node_tree.nodes if n.type == "BACKGROUND"), None)
    if bg is not None:
        tx.set(bg.inputs["Color"], "default_value", (*total, 1.0))
        tx.set(bg.inputs["Strength"], "default_value", 1.0)


def set_timing(tx: Setter, scene: bpy.types.Scene, options: ImportOptions,
               plans: Sequence[FilePlan]) -> None:
    """Frame range and current frame from the longest file's frames; a static import leaves
    them alone."""
    count = max((fp.frame_count for fp in plans), default=0)
    if count <= 0:
        return
    tx.set(scene, "frame_start", options.frame_start)
    tx.set(scene, "frame_end", options.frame_start + count - 1)
    tx.set(scene, "frame_current", options.frame_start)


def set_frame_rate(tx: Setter, scene: bpy.types.Scene, options: ImportOptions) -> None:
    """The frame rate the user chose (a fractional one as ``fps / fps_base``); with the
    Frame Rate option at "the scene's" (the default) nothing changes (semantics §24)."""
    rate = options.scene_rate()
    if rate is not None:
        tx.set(scene.render, "fps", rate[0])
        tx.set(scene.render, "fps_base", rate[1])


class CameraChoice:
    """Which of the imported cameras becomes the scene's: the first file's ``cam``, else the
    first fitted one."""

    def __init__(self) -> None:
        self.camera: bpy.types.Object | None = None
        self.from_file = False

    def offer(self, camera: bpy.types.Object | None, from_file: bool) -> None:
        if camera is not None and (self.camera is None or (from_file and not self.from_file)):
            self.camera, self.from_file = camera, from_file
