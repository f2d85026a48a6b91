"""UG lights and cameras → Blender lights, world colour and camera (semantics §6, issue 3).

* ``l name i;`` (ambient) adds ``i`` times its colour (white without one) to the world colour.
* ``l name i x y z;`` is a Sun whose light comes from (x, y, z): the Sun object's +Z axis points
  along (x, y, z) in the frame of the object it hangs on (so a light in a def moves with each
  instance), its strength is ``i`` and its colour the light's colour.
* ``cam``: ``-ep`` eye, ``-vc`` centre looked at, ``-ud`` up, ``-va`` full view angle(s) in
  degrees (one: across the frame's larger side; two: x and y, the y angle kept as the film's
  height, while the render's shape stays the scene's resolution), ``-fl`` focal length (mm),
  ``-fs`` film size (mm), ``-cl`` near and far clip, ``-og``/``-ps`` orthographic/perspective.
  What the file leaves out is fitted to the scene's bounding box; with no ``cam`` at all, a
  camera looks at the whole scene from the front right, above (not UG's default: UG had none
  we know of).

Everything here works in UG coordinates: the objects hang below the file's root object.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import cast

import bpy
import numpy as np
from mathutils import Matrix, Quaternion, Vector

from ..core.engine.colors import rgba
from ..core.engine.compiled_scene import CameraState
from ..core.engine.flatten import PlacedLight
from ..core.plan.import_plan import FilePlan
from ..core.plan.object_plan import ObjectPlan
from ..core.plan.options import ImportOptions
from ..core.ufo import model as m
from .objects import axis_matrix, tag

__all__ = [
    "FIT_DIRECTION_BLENDER",
    "ambient_rgb",
    "build_camera",
    "build_lights",
    "camera_matrix",
    "new_camera",
    "new_sun",
    "sun_rotation",
]

# the fitted camera looks from here toward the scene, in Blender's Z-up world
FIT_DIRECTION_BLENDER = (1.0, -1.0, 0.6)


def sun_rotation(direction: Sequence[float]) -> Quaternion:
    """The rotation taking +Z (where a Sun's light comes from) to ``direction``."""
    d = Vector(direction)
    if d.length == 0.0:
        return Quaternion()
    return Vector((0.0, 0.0, 1.0)).rotation_difference(d.normalized())


def new_sun(light: m.Light, color: m.Color | None) -> bpy.types.Light:
    """A Sun light datablock for a directional UG light."""
    data = bpy.data.lights.new(light.name or "light", "SUN")
    data.energy = float(light.values[0])
    r, g, b, _a = rgba(color) if color is not None else (1.0, 1.0, 1.0, 1.0)
    data.color = (r, g, b)
    return data


def ambient_rgb(lights: Sequence[PlacedLight]) -> tuple[float, float, float] | None:
    """The sum of the ambient lights (intensity × colour), or None if there is none."""
    total = np.zeros(3)
    found = False
    for pl in lights:
        if not pl.is_ambient:
            continue
        found = True
        rgb = rgba(pl.color)[:3] if pl.color is not None else (1.0, 1.0, 1.0)
        total += pl.intensity * np.asarray(rgb)
    return cast(tuple[float, float, float], tuple(float(v) for v in total)) if found else None


def camera_matrix(eye: Sequence[float], center: Sequence[float],
                  up: Sequence[float]) -> Matrix:
    """The matrix of a Blender camera (looking down its −Z, +Y up) at ``eye`` looking at
    ``center`` with ``up`` as up."""
    e, c = Vector(eye), Vector(center)
    z = e - c
    if z.length == 0.0:
        z = Vector((0.0, 0.0, 1.0))
    z.normalize()
    u = Vector(up)
    x = u.cross(z)
    if x.length < 1e-9:  # up along the line of sight: any perpendicular will do
        x = Vector((1.0, 0.0, 0.0)).cross(z)
        if x.length < 1e-9:
            x = Vector((0.0, 1.0, 0.0)).cross(z)
    x.normalize()
    y = z.cross(x)
    rot = Matrix((x, y, z)).transposed().to_4x4()
    return Matrix.Translation(e) @ rot


def _vertical_angle(data: bpy.types.Camera, scene: bpy.types.Scene) -> float:
    """The smaller of the camera's two view angles for the scene's frame shape."""
    rx = scene.render.resolution_x * scene.render.pixel_aspect_x
    ry = scene.render.resolution_y * scene.render.pixel_aspect_y
    a = data.angle  # spans the larger dimension (sensor_fit AUTO)
    ratio = min(rx, ry) / max(rx, ry)
    return 2.0 * math.atan(math.tan(a / 2.0) * ratio)


def new_camera(
    state: CameraState | None,
    bounds: tuple[np.ndarray, np.ndarray] | None,
    up_default: Sequence[float],
    fit_direction: Sequence[float],
    scene: bpy.types.Scene,
    scale: float,
    name: str,
) -> tuple[bpy.types.Camera, Matrix]:
    """A camera datablock and its matrix (in UG coordinates) for a ``cam`` statement's state,
    or fitted to ``bounds`` (lo, hi corners) when the file has none."""
    data = bpy.data.cameras.new(name)
    opts = state.options if state is not None else {}
    if bounds is None:
        lo, hi = np.zeros(3), np.zeros(3)
    else:
        lo, hi = bounds
    center_fit = (lo + hi) / 2.0
    radius = max(float(np.linalg.norm(hi - lo)) / 2.0, 1e-3)

    va = state.view_angle if state is not None else None
    fl = opts.get("-fl")
    fs = opts.get("-fs")
    if fs:
        data.sensor_width = float(fs[0])
        data.sensor_height = float(fs[-1])
    if fl:
        data.lens = float(fl[0])
    if va:
        # one angle spans the frame's larger side; two are the x and the y angle
        data.sensor_fit = "HORIZONTAL" if len(va) > 1 else "AUTO"
        angle = math.radians(float(va[0]))
        if 0.0 < angle < math.pi:
            if fl and not fs:  # focal length and angle: the film size follows
                data.sensor_width = 2.0 * data.lens * math.tan(angle / 2.0)
                data.sensor_height = data.sensor_width
            else:
                data.angle = angle
        angle_y = math.radians(float(va[1])) if len(va) > 1 else 0.0
        if 0.0 < angle_y < math.pi and not fs:  # the film's height gives the y angle
            data.sensor_height = 2.0 * data.lens * math.tan(angle_y / 2.0)
        data["ug_view_angle"] = [float(v) for v in va]
    if "-og" in opts:
        data.type = "ORTHO"

    center = Vector(state.center) if state is not None and state.center else Vector(center_fit)
    up = Vector(state.up) if state is not None and state.up else Vector(up_default)
    if state is not None and state.eye and Vector(state.eye) != center:
        eye = Vector(state.eye)
    else:
        d = Vector(fit_direction).normalized()
        half = _vertical_angle(data, scene) / 2.0
        dist = radius / math.sin(half) * 1.05 if data.type == "PERSP" else radius * 3.0
        eye = Vector(center_fit) + d * dist
        if state is None or not state.center:
            center = Vector(center_fit)
    dist = (eye - center).length
    if data.type == "ORTHO":
        data.ortho_scale = (2.0 * dist * math.tan(math.radians(float(va[0])) / 2.0)
                            if va else 2.2 * radius) * scale
    cl = opts.get("-cl")
    if cl and len(cl) == 2 and 0 < cl[0] < cl[1]:
        data.clip_start, data.clip_end = float(cl[0]) * scale, float(cl[1]) * scale
    else:
        far = (dist + 2.0 * radius) * 2.0 * scale
        if far > data.clip_end:
            data.clip_end = far
            data.clip_start = max(min(data.clip_start, far * 1e-4), far * 1e-6)
    return data, camera_matrix(eye, center, up)


# --- the builders: objects from the plan -------------------------------------------------------
def build_lights(fp: FilePlan, objects: dict[ObjectPlan, bpy.types.Object],
                 collection: bpy.types.Collection) -> dict[ObjectPlan, list[bpy.types.Object]]:
    """A Sun object for every directed light, below the object of the scope that holds it
    (one light datablock per statement, shared by its instances); returns the Suns of each
    object (they show and hide with it: :func:`.fcurves.animate`)."""
    datas: dict[int, bpy.types.Light] = {}
    suns: dict[ObjectPlan, list[bpy.types.Object]] = {}
    for plan, obj in objects.items():
        for light in plan.lights:
            if len(light.values) < 4:
                continue  # ambient: the world colour
            sc = plan.scope or fp.anim.root
            color = sc.lookup("colors", light.color) if light.color else None
            data = datas.get(id(light))
            if data is None:
                data = datas[id(light)] = new_sun(light, color)
                tag(data, light, str(fp.path), "")
            lo = bpy.data.objects.new(light.name or "light", data)
            collection.objects.link(lo)
            lo.parent = obj
            lo.rotation_mode = "QUATERNION"
            lo.rotation_quaternion = sun_rotation(light.values[1:4])
            if not fp.objects[plan].visible:
                lo.hide_viewport = lo.hide_render = True
            tag(lo, light, str(fp.path), f"l {light.name or ''}".strip())
            suns.setdefault(plan, []).append(lo)
    return suns


def build_camera(fp: FilePlan, root: bpy.types.Object, options: ImportOptions,
                 scene: bpy.types.Scene, collection: bpy.types.Collection
                 ) -> bpy.types.Object | None:
    """The file's ``cam``, or a camera fitted to the scene; none of the latter when the
    import is not to set the scene's camera (it would only be clutter)."""
    state = fp.frame.camera
    if state is None and not options.set_camera:
        return None
    fit = axis_matrix(options).to_3x3().inverted() @ Vector(FIT_DIRECTION_BLENDER)
    name = (state.name if state is not None and state.name else fp.name + " camera")
    data, mtx = new_camera(state, fp.bounds, options.up, fit, scene, abs(options.scale), name)
    cam = bpy.data.objects.new(name, data)
    collection.objects.link(cam)
    cam.parent = root
    cam.matrix_basis = mtx
    tag(cam, state.node if state is not None else None, str(fp.path),
        "cam" if state is not None else "fitted camera")
    return cam
