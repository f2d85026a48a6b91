"""``mkrobot``: a simple robot arm as UFO, for the robot scene of the report's Appendix A.

    mkrobot [-h HEIGHT] [-r ROTATION] [-d ELEVATION] [-e EXTENSION] [-t TWIST] [-a APERTURE]
            [--no-colors]

**This is our reconstruction.** The original UNIGRAFIX ``mkrobot`` is lost: the report only shows
the scene that calls it, with six time-dependent numbers. What each one means is inferred from
that scene (y is up, the floor is y = 0, the robot stands at the origin; a platform 90 high
stands at x = -140 and holds the paper plane, which the scene lifts by 10 while ``-h`` goes from
95 to 105, turns through 90° while ``-r`` goes from 180 to 90, and flies off once ``-a`` opens):

``-h HEIGHT`` (default 65)
    height of the shoulder (the arm's pivot) above the floor: the column telescopes.
    The scene: 65 → 95 to reach the plane, 95 → 105 to lift it.
``-r ROTATION`` (default 0)
    turn of the whole robot about the vertical (y) axis in degrees, in the sense of UG's
    ``-ry`` (right-handed): 0 points the arm along +x, 90 along -z, 180 along -x (the platform).
``-d ELEVATION`` (default 0)
    the arm's angle above the horizontal in degrees (negative: below): the scene waves it from
    35 to -35 and back to 0 as the robot wakes up.
``-e EXTENSION`` (default 0)
    how far the forearm slides out of the upper arm (0 or more): 5 → 60 in the scene, which
    puts the middle of the gripper 139 from the column's axis, where the plane sits.
``-t TWIST`` (default 0)
    roll of the gripper about the arm's axis in degrees, right-handed about the arm's outward
    direction (0: one jaw above the other; 90: side by side, to clamp the plane, which hangs
    nose down, flat in a vertical plane).
``-a APERTURE`` (default 30)
    the gap between the gripper's two jaws (0 or more): 30 open, 5 closed on the plane.

The robot is made of closed convex pieces, each with its faces counter-clockwise seen from
outside: an octagonal base (radius 22, 8 high), an octagonal column up to the shoulder, a
shoulder block, the upper arm (70 long, 8 thick), the forearm (60 long, 5 thick), a wrist plate
and two jaws (12 long). Each piece is coloured with colours the output defines itself
(``mkrobot_steel``, ``mkrobot_dark``, ``mkrobot_orange``); ``--no-colors`` leaves the faces
uncoloured so that the instance's colour shows. Vertex names are ``<piece><k>`` (``base0``,
``jaw_a3``, …). Errors are printed as ``mkrobot: message`` on standard error, with exit status 2.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..core.engine.frame_writer import exact
from .command import ArgumentParser, UsageError, finite_float, join_number_values, run
from .polyhedra import Polyhedron

PROG = "mkrobot"

# Dimensions (scene units).
BASE_RADIUS, BASE_HEIGHT = 22.0, 8.0
COLUMN_RADIUS = 7.0
SHOULDER = (9.0, 7.0, 9.0)  # half sizes x, y, z of the shoulder block
UPPER_ARM_LENGTH, UPPER_ARM_HALF = 70.0, 4.0
FOREARM_START, FOREARM_LENGTH, FOREARM_HALF = 10.0, 60.0, 2.5
WRIST_DEPTH, WRIST_HALF_Z = 3.0, 4.0
JAW_LENGTH, JAW_THICKNESS, JAW_HALF_Z = 12.0, 2.0, 3.0
MIN_HEIGHT = BASE_HEIGHT + SHOULDER[1] + 1.0  # the shoulder clears the base

COLORS = {
    "mkrobot_steel": "c mkrobot_steel 0.75;",
    "mkrobot_dark": "c mkrobot_dark 0.35;",
    "mkrobot_orange": "c mkrobot_orange 1 30 1;",
}

# Faces of a box whose corner k is at (x_k, y_k, z_k) = bits (4, 2, 1) of k: those of the
# shape library's cube, counter-clockwise seen from outside.
_BOX_FACES = ((2, 0, 1, 3), (1, 0, 4, 5), (4, 0, 2, 6), (3, 1, 5, 7), (6, 2, 3, 7), (5, 4, 6, 7))


@dataclass(frozen=True, slots=True)
class Pose:
    """The six parameters of the robot scene (see the module docstring)."""

    height: float = 65.0
    rotation: float = 0.0
    elevation: float = 0.0
    extension: float = 0.0
    twist: float = 0.0
    aperture: float = 30.0

    def check(self) -> None:
        """ValueError naming the option whose value the robot cannot take."""
        if self.height < MIN_HEIGHT:
            raise ValueError(f"-h must be at least {exact(MIN_HEIGHT)} (the shoulder has to "
                             f"clear the base), not {exact(self.height)}")
        if self.extension < 0:
            raise ValueError(f"-e must be 0 or more, not {exact(self.extension)}")
        if self.aperture < 0:
            raise ValueError(f"-a must be 0 or more, not {exact(self.aperture)}")


@dataclass(frozen=True, slots=True)
class Part:
    """One closed convex piece of the robot: its name (the vertex name prefix) and solid."""

    name: str
    solid: Polyhedron


def _rot(axis: int, degrees: float) -> np.ndarray:
    """Right-handed 3×3 rotation about x (0), y (1) or z (2), like UG's ``-rx/-ry/-rz``."""
    a = math.radians(degrees)
    c, s = math.cos(a), math.sin(a)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    m = np.eye(3)
    m[i, i], m[i, j], m[j, i], m[j, j] = c, -s, s, c
    return m


def box(lo: Sequence[float], hi: Sequence[float], frame: np.ndarray, origin: Sequence[float],
        color: str | None) -> Polyhedron:
    """The box ``lo``…``hi`` (local coordinates), placed by the rotation ``frame`` and then
    moved to ``origin``."""
    corners = np.array([[(hi if k & 4 else lo)[0], (hi if k & 2 else lo)[1],
                         (hi if k & 1 else lo)[2]] for k in range(8)], dtype=float)
    world = corners @ frame.T + np.asarray(origin, dtype=float)
    return Polyhedron(world, _BOX_FACES, (color,) * 6)


def prism(radius: float, y0: float, y1: float, frame: np.ndarray, sides: int,
          color: str | None) -> Polyhedron:
    """An upright prism on a regular ``sides``-gon of circumradius ``radius``, from y0 to y1,
    turned by ``frame`` about the vertical axis through the origin."""
    angles = 2 * math.pi * (np.arange(sides) + 0.5) / sides
    ring = np.stack([radius * np.cos(angles), np.zeros(sides), radius * np.sin(angles)], axis=1)
    low, high = ring + np.array([0.0, y0, 0.0]), ring + np.array([0.0, y1, 0.0])
    vertices = np.concatenate([low, high]) @ frame.T
    n = sides
    # going round with the angle takes +x towards +z: clockwise seen from above (+y)
    bottom = tuple(range(n))  # counter-clockwise seen from below
    top = tuple(range(2 * n - 1, n - 1, -1))  # counter-clockwise seen from above
    sides_ = tuple((i, n + i, n + (i + 1) % n, (i + 1) % n) for i in range(n))
    faces = (bottom, top, *sides_)
    return Polyhedron(vertices, faces, (color,) * len(faces))


def build(pose: Pose, colors: bool = True) -> list[Part]:
    """The robot's pieces in the given pose (checked first: ValueError)."""
    pose.check()
    steel, dark, orange = (("mkrobot_steel", "mkrobot_dark", "mkrobot_orange") if colors
                           else (None, None, None))
    turn = _rot(1, pose.rotation)
    arm = turn @ _rot(2, pose.elevation)  # local x along the arm, y up from it
    hand = arm @ _rot(0, pose.twist)
    shoulder = (0.0, pose.height, 0.0)
    e, half_gap = pose.extension, pose.aperture / 2
    wrist_x = FOREARM_START + FOREARM_LENGTH + e
    jaw_x = wrist_x + WRIST_DEPTH
    jaw_outer = half_gap + JAW_THICKNESS
    sx, sy, sz = SHOULDER
    parts = [
        Part("base", prism(BASE_RADIUS, 0.0, BASE_HEIGHT, turn, 8, dark)),
        Part("column", prism(COLUMN_RADIUS, BASE_HEIGHT, pose.height - sy, turn, 8, steel)),
        Part("shoulder", box((-sx, -sy, -sz), (sx, sy, sz), arm, shoulder, orange)),
        Part("upper_arm", box((sx, -UPPER_ARM_HALF, -UPPER_ARM_HALF),
                              (UPPER_ARM_LENGTH, UPPER_ARM_HALF, UPPER_ARM_HALF),
                              arm, shoulder, orange)),
        Part("forearm", box((FOREARM_START + e, -FOREARM_HALF, -FOREARM_HALF),
                            (wrist_x, FOREARM_HALF, FOREARM_HALF), arm, shoulder, steel)),
        Part("wrist", box((wrist_x, -jaw_outer, -WRIST_HALF_Z),
                          (jaw_x, jaw_outer, WRIST_HALF_Z), hand, shoulder, dark)),
        Part("jaw_a", box((jaw_x, half_gap, -JAW_HALF_Z),
                          (jaw_x + JAW_LENGTH, jaw_outer, JAW_HALF_Z), hand, shoulder, steel)),
        Part("jaw_b", box((jaw_x, -jaw_outer, -JAW_HALF_Z),
                          (jaw_x + JAW_LENGTH, -half_gap, JAW_HALF_Z), hand, shoulder, steel)),
    ]
    return parts


def grip_point(pose: Pose) -> np.ndarray:
    """Where the middle of the gripper (between the jaws, halfway along them) is."""
    x = FOREARM_START + FOREARM_LENGTH + pose.extension + WRIST_DEPTH + JAW_LENGTH / 2
    arm = _rot(1, pose.rotation) @ _rot(2, pose.elevation)
    grip: np.ndarray = arm @ np.array([x, 0.0, 0.0]) + (0.0, pose.height, 0.0)
    return grip


def write_robot(parts: Sequence[Part], header: str | None = None,
                colors: bool = True) -> str:
    """The pieces as UFO text: the colours (if used), then each piece's vertices and faces."""
    out: list[str] = []
    if header:
        out.append("{ " + header + " }\n")
    if colors:
        out += [c + "\n" for c in COLORS.values()]
    for part in parts:
        name = part.name
        out += [f"v {name}{k} {exact(x)} {exact(y)} {exact(z)};\n"
                for k, (x, y, z) in enumerate(part.solid.vertices.tolist())]
        for f, color in zip(part.solid.faces, part.solid.colors, strict=True):
            names = " ".join(f"{name}{i}" for i in f)
            out.append(f"f ({names}){' ' + color if color else ''};\n")
    return "".join(out)


OPTIONS = (("-h", "height", 65.0, "shoulder height above the floor"),
           ("-r", "rotation", 0.0, "turn about the vertical axis, degrees (0: arm along +x)"),
           ("-d", "elevation", 0.0, "arm angle above the horizontal, degrees"),
           ("-e", "extension", 0.0, "forearm extension (0 or more)"),
           ("-t", "twist", 0.0, "gripper roll about the arm, degrees"),
           ("-a", "aperture", 30.0, "gap between the jaws (0 or more)"))


def build_parser() -> ArgumentParser:
    p = ArgumentParser(
        prog=PROG, add_help=False,
        description="Print a simple robot arm as UFO (our reconstruction of the lost UNIGRAFIX "
        "mkrobot of the report's robot scene).",
    )
    for flag, dest, default, text in OPTIONS:
        p.add_argument(flag, dest=dest, type=finite_float, default=default,
                       metavar=dest.upper(), help=f"{text} (default {exact(default)})")
    p.add_argument("--no-colors", dest="colors", action="store_false",
                   help="leave the faces uncoloured (the instance's colour shows)")
    p.add_argument("--help", action="help", default=argparse.SUPPRESS,
                   help="show this help and exit")
    return p


def main(argv: list[str] | None = None) -> int:
    args_list = sys.argv[1:] if argv is None else list(argv)

    def body() -> str:
        args = build_parser().parse_args(join_number_values(args_list,
                                                            [o[0] for o in OPTIONS]))
        pose = Pose(args.height, args.rotation, args.elevation, args.extension, args.twist,
                    args.aperture)
        try:
            parts = build(pose, args.colors)
        except ValueError as e:
            raise UsageError(str(e)) from None
        flags = " ".join(f"{flag} {exact(getattr(pose, dest))}" for flag, dest, _, _ in OPTIONS)
        return write_robot(parts, f"mkrobot {flags} (bump_blender's reconstruction)",
                           args.colors)

    return run(PROG, body)


if __name__ == "__main__":
    raise SystemExit(main())
