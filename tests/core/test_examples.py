"""The scenes of examples/ (issue 7): every one runs through the ``bump`` command for its frames,
and what it shows at chosen times is what the report's words say.

Each example's header names what it is, where in the report it comes from and the commands that
run it; :func:`commands` reads the ``bump`` and ``bump-render`` lines from it, so the header and
the test cannot drift apart. Scenes without mexecute are run for every frame of their header's
command; the three that call our filters (``ugtrunc``, ``ugstar``, ``mkrobot``, one process per
call) are run over the same span of T with a coarser step that hits the times of interest.

Every expected number is worked out by hand from the scene text, in the comment next to it.
Rotations are right-handed in degrees (``-ry θ`` takes (x, y, z) to (x cos θ + z sin θ, y,
-x sin θ + z cos θ)); the shape library's solids are centred on the origin with circumradius √3.
"""

from __future__ import annotations

import math
import re
from collections import Counter
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from rotations import ry, rz

from bump_blender.cli.bump import main as bump
from bump_blender.core.engine.compiled_scene import CompiledScene
from bump_blender.core.engine.execute import ExecPolicy
from bump_blender.core.ufo.files import SHAPES_DIR
from bump_blender.core.ufo.parser import parse_file

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
SCENES = {  # file: the report's section, as the header says it
    "platonic.ufo": "Appendix A",
    "octastar.ufo": "Appendix A",
    "robot.ufo": "Appendix A",
    "planets.ufo": "section 3.3",
    "turning_cube.ufo": "section 3.2",
    "quadrilateral.ufo": "section 3.4.1",
    "truncate.ufo": "section 3.4.2",
    "roll.ufo": "Appendix C section 2",
    "spinning_cubes.ufo": "Appendix C section 3",
    "leap_and_spin.ufo": "Appendix C section 4",
    "twinkle.ufo": "Appendix C section 4",
    "squid.ufo": "Appendix C section 5",
}
EXEC = {"octastar.ufo", "robot.ufo", "truncate.ufo"}  # call our console scripts
# the mexecute scenes' coarser runs (t0, dt, n): same first and last T as the header's command
COARSE = {"octastar.ufo": (0, 12.5, 11), "robot.ufo": (0, 1, 10), "truncate.ufo": (0, 12.5, 9)}

BUMP_LINE = re.compile(r"^\s+bump (examples/(\S+)) (\S+) (\S+) (\d+) -p out/(\S+)/frame"
                       r"( --allow-exec)?$", re.M)
RENDER_LINE = re.compile(r"^\s+bump-render (examples/(\S+)) (\S+) (\S+) (\d+) -o out/(\S+?)"
                         r"( --allow-exec)?(?: \\\n\s+| )--video out/(\S+)\.mp4$", re.M)


def text(name: str) -> str:
    return (EXAMPLES / name).read_text()


def header(name: str) -> str:
    t = text(name)
    assert t.startswith("{"), f"{name} does not start with its header comment"
    return t[: t.index("}") + 1]


@cache
def commands(name: str) -> tuple[tuple[float, float, int], bool]:
    """(t0, dt, n) of the header's bump command, and whether it passes --allow-exec."""
    h = header(name)
    b = BUMP_LINE.findall(h)
    r = RENDER_LINE.findall(h)
    assert len(b) == 1 and len(r) == 1, f"{name}: header needs one bump and one bump-render line"
    b, r = b[0], r[0]
    stem = name.removesuffix(".ufo")
    assert b[1] == r[1] == name and b[5] == r[5] == r[7] == stem, (b, r)
    assert b[2:5] == r[2:5], f"{name}: bump and bump-render lines differ in their frames"
    assert bool(b[6]) == bool(r[6]), f"{name}: --allow-exec on one line only"
    return (float(b[2]), float(b[3]), int(b[4])), bool(b[6])


def at(frames: dict[float, list], T: float) -> list:
    """The written frame at T (frame times are t0 + k·dt, so compare with a tolerance)."""
    (key,) = [k for k in frames if math.isclose(k, T, abs_tol=1e-9)]
    return frames[key]


def faces_of(frame) -> list[tuple[str | None, np.ndarray]]:
    """(colour name, outline) of every face of a flattened frame."""
    return [(c.name if c else None, contours[0]) for c, contours, _ in frame.faces()]


def read_frame(path: Path) -> list[tuple[str | None, np.ndarray]]:
    """A frame written by ``bump -p``, parsed back (it is plain, flattened UNIGRAFIX)."""
    return faces_of(CompiledScene(parse_file(path)).frame(0.0))


@cache
def animation(name: str) -> CompiledScene:
    return CompiledScene(parse_file(EXAMPLES / name), exec_policy=ExecPolicy.allowing(name in EXEC))


def piece_faces(name: str, T: float, instance: str) -> list[np.ndarray]:
    """Outlines of the faces that instance ``instance`` (anywhere on the path) shows at T."""
    return [c[0] for _, c, p in animation(name).frame(T).faces()
            if any(i.name == instance for i in p.path)]


def points(outlines) -> np.ndarray:
    return np.unique(np.round(np.concatenate(outlines), 9), axis=0)


def has_point(outlines, p, tol=1e-6) -> bool:
    return bool((np.abs(np.concatenate(outlines) - np.asarray(p, float)).max(axis=1) < tol).any())


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Each scene run through ``bump -p`` (once): {name: {T: faces of the written frame}}."""
    done: dict[str, dict[float, list]] = {}

    def get(name: str) -> dict[float, list]:
        if name not in done:
            (t0, dt, n), allow = commands(name)
            if name in COARSE:
                c0, cdt, cn = COARSE[name]
                assert (c0, c0 + (cn - 1) * cdt) == (t0, t0 + (n - 1) * dt)  # the same span
                t0, dt, n = c0, cdt, cn
            out = tmp_path_factory.mktemp(name.removesuffix(".ufo"))
            argv = [str(EXAMPLES / name), str(t0), str(dt), str(n), "-p", str(out / "frame"),
                    "--no-progress"] + (["--allow-exec"] if allow else [])
            assert bump(argv) == 0, f"bump {' '.join(argv)} failed"
            written = sorted(out.iterdir(), key=lambda p: int(p.suffix[1:]))
            assert [p.name for p in written] == [f"frame.{k}" for k in range(n)]
            done[name] = {t0 + k * dt: read_frame(p) for k, p in enumerate(written)}
        return done[name]

    return get


# --- the examples folder and the headers ----------------------------------------------------------
def test_the_examples_are_the_reports_scenes():
    assert {p.name for p in EXAMPLES.glob("*.ufo")} == set(SCENES)


@pytest.mark.parametrize("name", sorted(SCENES))
def test_header_says_what_where_and_how(name):
    h = header(name)
    assert h.startswith(f"{{ {name} -- "), "header opens with the file's name and what it is"
    assert f"Report: {SCENES[name]}" in " ".join(h.split())
    (_, dt, n), allow = commands(name)
    body = re.sub(r"\{[^{}]*\}", " ", text(name))  # comments do not nest in these files
    assert allow == ("(mexecute" in body) == (name in EXEC)
    assert "cam " in body, "every example frames its action with a camera"
    assert n >= 21 and dt > 0


@pytest.mark.parametrize("shape", ["octa", "cube"])
def test_copied_shapes_match_the_library(shape):
    """examples/octa and examples/cube (for "cat octa", "cat cube") are the library's solids."""
    ours = (EXAMPLES / shape).read_text().split("}\n", 1)[1]
    lib = (SHAPES_DIR / f"{shape}.ug").read_text().split("}\n", 1)[1]
    assert ours == lib


# --- every frame through bump -p ------------------------------------------------------------------
@pytest.mark.parametrize("name", sorted(set(SCENES) - EXEC))
def test_bump_writes_every_frame(name, runs):
    """The header's command, every frame; each written frame shows the engine's faces."""
    frames = runs(name)
    (_, _, n), _ = commands(name)
    assert len(frames) == n
    anim = animation(name)
    for T, faces in list(frames.items())[:: max(1, n // 12)]:
        expect = faces_of(anim.frame(T))
        assert len(faces) == len(expect)
        assert np.allclose(np.concatenate([f for _, f in faces]),
                           np.concatenate([f for _, f in expect]), atol=1e-6)


# --- Appendix A: the box that produces the Platonic solids ----------------------------------------
def test_platonic_solids_come_out_one_by_one(runs):
    frames = runs("platonic.ufo")
    # box 10 faces + lid 2; tetra (4) from T=20, cube (6) 25, octa (8) 30, dodeca (12) 35,
    # icos (20) 40; the container disappears from T=60 (for 50)
    expect = {0: 12, 19: 12, 20: 16, 24: 16, 25: 22, 29: 22, 30: 30, 35: 42, 40: 62, 59: 62,
              60: 50, 100: 50}
    assert {T: len(at(frames, T)) for T in expect} == expect


def test_platonic_solids_fly_to_their_spline_ends():
    # turn first (about the solid's own centre), then the translations: at T=100 each cspline
    # holds its last key, so tetra is at (6 + 5, 15, -20), cube (3 + 5, -5, -20),
    # dodeca (-3 - 5, -5, -20), icos (-6 - 5, 15, -20); octa never leaves the origin
    ends = {"tetra": (11, 15, -20), "cube": (8, -5, -20), "octa": (0, 0, 0),
            "dodeca": (-8, -5, -20), "icos": (-11, 15, -20)}
    for solid, centre in ends.items():
        r = np.linalg.norm(points(piece_faces("platonic.ufo", 100, solid)) - centre, axis=1)
        assert np.allclose(r, math.sqrt(3)), solid
    # before the flight (T=50) they stand in a row along x: 6, 3, 0, -3, -6
    for solid, x in {"tetra": 6, "cube": 3, "octa": 0, "dodeca": -3, "icos": -6}.items():
        r = np.linalg.norm(points(piece_faces("platonic.ufo", 50, solid)) - (x, 0, 0), axis=1)
        assert np.allclose(r, math.sqrt(3)), solid


def test_platonic_box_slides_and_its_lid_falls_open():
    # container: linear -tx (0 -12) (20 6) (70 -24): x = -3 at T=10, 6 at 20, -9 at 45
    for T, x in {10: -3, 20: 6, 45: -9}.items():
        box = points(piece_faces("platonic.ufo", T, "box"))
        assert np.allclose(box.mean(axis=0), (x, 0, 0)), T
        assert np.allclose(np.abs(box - (x, 0, 0)), 1.5)  # -sa 1.5 of the ±1 box
    # T=20: the turn is done (ry 0) and the lid has turned -90 about its bottom edge x=1, y=-1:
    # (1, 1, z) goes to (3, -1, z), so, scaled 1.5 and moved by 6, the lid lies at y = -1.5,
    # reaching out to x = 6 + 4.5
    lid = points(piece_faces("platonic.ufo", 20, "lid"))
    assert np.allclose(lid[:, 1], -1.5) and np.isclose(lid[:, 0].max(), 10.5)


# --- Appendix A: the octahedron through ugstar ----------------------------------------------------
def test_octastar_takes_turns_and_grows_spikes(runs):
    frames = runs("octastar.ufo")  # T = 0, 12.5, 25 … 125
    # filter: 8 faces always. octa (8) shows before 12.5 and from 87.5; larger (24 triangles
    # once ugstar's height is above 0; -h 0 prints the octahedron itself) from 12.5 to 50;
    # smaller (24) from 50 to 87.5
    expect = {0: 16, 12.5: 16, 25: 32, 37.5: 32, 50: 32, 62.5: 32, 75: 32, 87.5: 16, 100: 16,
              125: 16}
    assert {T: len(at(frames, T)) for T in expect} == expect
    # every octahedron and star sits on the path at y = 1, z = -3; cspline -tx (0 -6) (50 6)
    # (100 -6) is at its keys at T = 0, 50, 100 (and holds -6 after)
    for T, x, radius in ((0, -6, math.sqrt(3)), (50, 6, 3.5), (100, -6, math.sqrt(3)),
                         (125, -6, math.sqrt(3))):
        solid = [f for c, f in at(frames, T) if c == "yellow"]
        r = np.linalg.norm(points(solid) - (x, 1, -3), axis=1)
        # smaller at T=50: ugstar -h 2.5 on faces whose inradius is 1: apexes 3.5 out
        assert np.isclose(r.max(), radius), T
    # at T=25 larger's height is 2.5 (25-12.5)/25 = 1.25: apexes 2.25 from the centre
    star = points([f for c, f in at(frames, 25) if c == "yellow"])
    assert np.isclose(np.linalg.norm(star - star.mean(axis=0), axis=1).max(), 2.25, atol=1e-3)
    # the filter is a square frame (x = 0, -sa 3, lifted by 1 and moved -3 in z)
    frame = points([f for c, f in at(frames, 0) if c == "orange"])
    assert np.allclose(frame[:, 0], 0) and np.isclose(frame[:, 1].max(), 1 + 3.75)


# --- Appendix A: the robot and the plane ----------------------------------------------------------
def test_robot_picks_up_the_plane_and_lets_it_fly(runs):
    frames = runs("robot.ufo")  # T = 0 … 9
    robot_faces = 2 * (8 + 2) + 6 * 6  # mkrobot: two octagonal prisms, six boxes
    for T, faces in frames.items():
        # floor 1, platform 6, plane 3 (hidden from T=9)
        assert len(faces) == robot_faces + 1 + 6 + (3 if T < 9 else 0), T
    robot = {T: points([f for c, f in faces if c and c.startswith("mkrobot_")])
             for T, faces in frames.items()}
    plane = {T: [f for c, f in faces if c == "yellow"] for T, faces in frames.items()}
    # T=0: -r 0, the arm points along +x; T=5: -r 180, -d 0, -e 60: the jaws' ends reach
    # x = -(10 + 60 + 60 + 3 + 12) = -145, over the platform at x = -140; T=7: -r 90 (-z)
    assert robot[0][:, 0].max() > 60 and robot[0][:, 0].min() > -23
    assert np.isclose(robot[5][:, 0].min(), -145)
    assert np.isclose(robot[7][:, 2].min(), -145)
    # the plane's nose (0, 6, 0): -sa 3 -rx 90 gives (0, 0, 18); + (140, 91, 8); then the
    # move's -ry 180 (until T=6): (-140, 91, -26). At T=8: -ry 90 gives (26, 91, -140), then
    # -tx 392 (8-7)/2 = 196 and -ty 10: (222, 101, -140)
    assert has_point(plane[0], (-140, 91, -26)) and has_point(plane[5], (-140, 91, -26))
    assert has_point(plane[8], (222, 101, -140))


# --- section 3.3: planets -------------------------------------------------------------------------
def test_planets_circle(runs):
    frames = runs("planets.ufo")
    assert all(len(f) == 40 for f in frames.values())  # two icosahedra
    # planet2 (-sa 0.5 -tx 5, then -ry from -90 to 90): (0, 0, 5), (5, 0, 0), (0, 0, -5)
    for T, centre in ((0, (0, 0, 5)), (0.5, (5, 0, 0)), (1, (0, 0, -5))):
        p2 = points(piece_faces("planets.ufo", T, "planet2"))
        assert np.allclose(np.linalg.norm(p2 - centre, axis=1), math.sqrt(3) / 2), T
        p1 = points(piece_faces("planets.ufo", T, "planet1"))
        assert np.allclose(np.linalg.norm(p1, axis=1), math.sqrt(3)), T


# --- section 3.2: the turning cube ----------------------------------------------------------------
def test_turning_cube_turns_from_minus_135_to_45():
    # corner (1, 1, 1) scaled 6: -ry -45, then the move's -ry (-90 … 90) and -tx (0 … 100)
    for T, turn in ((0, -135), (0.5, -45), (1, 45)):
        corner = np.add(ry((6, 6, 6), turn), (100 * T, 0, 0))
        assert has_point(piece_faces("turning_cube.ufo", T, "cubeinstance"), corner), T
    # at T = 1, +45 takes (6, 6, 6) to (6√2, 6, 0): the corner is on the x axis's plane z = 0
    assert has_point(piece_faces("turning_cube.ufo", 1, "cubeinstance"),
                     (100 + 6 * math.sqrt(2), 6, 0))
    # before T = 0 the move adds nothing: only the instance's -ry -45
    assert has_point(piece_faces("turning_cube.ufo", -0.5, "cubeinstance"), ry((6, 6, 6), -45))


# --- section 3.4.1: meval -------------------------------------------------------------------------
def test_quadrilateral_top_vertices_meet(runs):
    frames = runs("quadrilateral.ufo")
    for T, faces in frames.items():
        (colour, outline), = faces
        assert colour == "green"
        # A = (1-T, 1, 0), B, C fixed, D = (T-1, 1, 0)
        assert np.allclose(outline, [(1 - T, 1, 0), (1, -1, 0), (-1, -1, 0), (T - 1, 1, 0)])


# --- section 3.4.2 and Appendix C section 6: ugtrunc ----------------------------------------------
def test_truncate_cube_to_cuboctahedron_and_back(runs):
    frames = runs("truncate.ufo")  # T = 0, 12.5 … 100

    def sides(T, colour):
        return Counter(len(f) for c, f in at(frames, T) if c == colour)

    cube, trunc, cubocta = {4: 6}, {3: 8, 8: 6}, {3: 8, 4: 6}
    # shape (yellow): -t T/50 up to 50, then 2 - T/50, on the report's scale (semantics §20):
    # the cuboctahedron at T = 50 only, as the report says
    for T, want in ((0, cube), (12.5, trunc), (25, trunc), (37.5, trunc), (50, cubocta),
                    (62.5, trunc), (75, trunc), (87.5, trunc), (100, cube)):
        assert sides(T, "yellow") == want, T
    # shape2 (blue): -t T/100, the cuboctahedron at T = 100
    for T, want in ((0, cube), (12.5, trunc), (50, trunc), (87.5, trunc), (100, cubocta)):
        assert sides(T, "blue") == want, T
    # the cuboctahedron's 12 vertices are the cube's edge midpoints: distance √2 from the centre
    # (yellow stands at -tx 2.5, after -ry 30 about its own centre)
    mid = points([f for c, f in at(frames, 50) if c == "yellow"])
    assert len(mid) == 12
    assert np.allclose(np.linalg.norm(mid - (2.5, 0, 0), axis=1), math.sqrt(2))
    end = points([f for c, f in at(frames, 100) if c == "blue"])  # blue stands at -tx -2.5
    assert len(end) == 12
    assert np.allclose(np.linalg.norm(end - (-2.5, 0, 0), axis=1), math.sqrt(2))


# --- Appendix C section 2: the rolling S-curve ----------------------------------------------------
def test_roll_follows_the_s_curve(runs):
    frames = runs("roll.ufo")
    assert all(len(f) == 8 + 1 + 8 + 4 + 4 for f in frames.values())  # wheel, two tetras

    def back(T):  # the wheel's 8-sided back face (z = -2)
        (outline,) = [o for o in piece_faces("roll.ufo", T, "wheel") if len(o) == 8]
        return outline

    # local time 1 + T/100; Catmull-Rom on (0 0) (1 50) (2 100) (3 150) and (0 0) (1 -50)
    # (2 50) (3 0): at local 1 the key (50, -50), at 2 the key (100, 50); halfway (u = 1/2,
    # weights -1/16, 9/16, 9/16, -1/16): x = (-0 + 9·50 + 9·100 - 150)/16 = 75,
    # y = (-0 - 9·50 + 9·50 - 0)/16 = 0
    for T, (x, y), turn in ((0, (50, -50), 0), (50, (75, 0), 180), (100, (100, 50), 360)):
        outline = back(T)
        assert np.allclose(outline.mean(axis=0), (x, y, -2)), T
        # the vertex o0 (10, 0, -2), turned by -rz 360 (T/100) about the wheel's centre
        assert has_point([outline], np.add(rz((10, 0, -2), turn), (x, y, 0))), T


# --- Appendix C section 3: the array of spinning cubes --------------------------------------------
def test_spinning_cubes(runs):
    frames = runs("spinning_cubes.ufo")
    assert all(len(f) == 11 * 6 for f in frames.values())  # ten array copies and copycube
    # copycube (-tx 10 -ty 6) swings round y: at T = 11.25 a quarter turn, (0, 6, -10); at
    # T = 45, 90 and 135 it is back at (10, 6, 0), and stays there
    for T, centre in ((0, (10, 6, 0)), (11.25, (0, 6, -10)), (22.5, (-10, 6, 0)),
                      (45, (10, 6, 0)), (135, (10, 6, 0)), (200, (10, 6, 0))):
        c = points(piece_faces("spinning_cubes.ufo", T, "copycube"))
        assert np.allclose(c.mean(axis=0), centre), T
    # each array cube spins about its own centre (3k, 0, 0): at T = 5.625 it has turned 45°,
    # so it reaches √2 along x
    cubes = piece_faces("spinning_cubes.ufo", 5.625, "cubearray")
    xs = points(cubes)[:, 0]
    assert np.isclose(xs.max(), 27 + math.sqrt(2)) and np.isclose(xs.min(), -math.sqrt(2))
    assert np.isclose(points(piece_faces("spinning_cubes.ufo", 45, "cubearray"))[:, 0].max(), 28)


# --- Appendix C section 4: leap_and_spin and twinkle ----------------------------------------------
def test_leap_and_spin_steps_then_spins(runs):
    frames = runs("leap_and_spin.ufo")
    assert all(len(f) == 6 + 4 * 4 for f in frames.values())

    def centre(T):
        return points(piece_faces("leap_and_spin.ufo", T, "hopper")).mean(axis=0)

    # step keys at 0, 5, 10, 15: the cube jumps, holding each place until the next key
    for T, at in ((0, 0), (4.5, 0), (5, 10), (9.5, 10), (10, 20), (15, 30), (30, 30)):
        assert np.allclose(centre(T), (at, at, 0)), T
    # the nested spin (15 10 1) comes after the steps, so it turns the cube about the y axis
    # through the origin: a quarter turn at T = 17.5 takes the centre (30, 30, 0) to
    # (0, 30, -30) and the corner (33, 33, 3) to (3, 33, -33); a half turn at T = 20 to (-30, 30, 0)
    assert np.allclose(centre(17.5), (0, 30, -30)) and np.allclose(centre(20), (-30, 30, 0))
    hop = piece_faces("leap_and_spin.ufo", 17.5, "hopper")
    assert has_point(hop, ry((33, 33, 3), 90)) and has_point(hop, (3, 33, -33))


def test_twinkle_timing(runs):
    frames = runs("twinkle.ufo")  # T = 0, 0.5 … 40

    def shown(T):
        return {c for c, _ in at(frames, T)}, len(at(frames, T))

    # star1 (white, 8): hidden 0-5, 10-15 …; star2 (pale): visible until its mapply starts at
    # 5, then hidden 5-10, 15-20 …; star3 (white, period 5): hidden 0-2.5, 5-7.5 …;
    # moon (20): hidden 0-5, then always
    counts = {0: 8, 2.5: 16, 4.5: 16, 5: 28, 7.5: 36, 10: 28, 12.5: 36, 15: 28, 37.5: 36,
              39.5: 36, 40: 28}
    assert {T: shown(T)[1] for T in counts} == counts
    assert shown(0)[0] == {"pale"} and shown(7.5)[0] == {"white", "moonlight"}


# --- Appendix C section 5: the squid --------------------------------------------------------------
def test_squid_tentacles_turn(runs):
    frames = runs("squid.ufo")
    assert all(len(f) == 12 + 3 * 2 for f in frames.values())
    # tentacle tip (0.8, -3, 0.8) under -rx, -ry, -rz of 360 T + 120, 240, 360
    tip = (0.8, -3.0, 0.8)

    def rx(p, deg):
        c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
        x, y, z = p
        return (x, y * c - z * s, y * s + z * c)

    for T in (0, 0.24, 0.5):  # frames 0, 12, 25 of T = 0, 0.02 … 1
        faces = [f for _, f in at(frames, T) if len(f) == 3]
        for turn in (rx(tip, 360 * T + 120), ry(tip, 360 * T + 240), rz(tip, 360 * T + 360)):
            assert has_point(faces, turn), T
