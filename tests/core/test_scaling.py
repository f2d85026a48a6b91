"""No step of ``bump -p`` grows faster than linearly in the number of instances, motions or
copies (issue 21, item 2): each shape is parsed, compiled, flattened and written at 1× and 4×
its size, and at every step 4× may take at most 6× the time (linear is 4×; the margin absorbs
the load of a shared machine). Each size is timed best of three, the sizes alternating, in CPU
time (the process's own: the other users of a loaded machine change it far less than the wall
clock); a step taking under 20 ms at 4× is not judged (timer noise)."""

from __future__ import annotations

import gc
import time
from collections.abc import Callable

import pytest

from bump_blender.core.engine.compiled_scene import CompiledScene
from bump_blender.core.engine.frame_writer import write_frame
from bump_blender.core.ufo.parser import parse_text

MAX_RATIO = 6.0
CUBE = ("def cube;\nv a 0 0 0;\nv b 1 0 0;\nv c 0 1 0;\nv d 0 0 1;\n"
        "f (a b c);\nf (a b d);\nf (a c d);\nf (b c d);\nend;\n")
SPIN = "(mdef sp 0 1 (linear -ry (0 0) (1 90)))\n"


def mapplys(n: int) -> str:
    return CUBE + SPIN + "".join(f"i o{k} (cube); (mapply o{k} (sp 0 1));\n" for k in range(n))


def moves(n: int) -> str:
    return CUBE + "".join(f"i o{k} (cube); (move o{k} 0 4 (linear -tx (0 0) (4 {k})))\n"
                          for k in range(n))


def instances(n: int) -> str:
    return CUBE + "".join(f"i (cube -tx {k} -ry 30);\n" for k in range(n))


def array(n: int) -> str:
    return CUBE + f"a (cube -ry 30) {n} -tx 1.5;\n"


def mdefs(n: int) -> str:
    return "".join(f"(mdef m{k} 0 1 (linear -tx (0 0) (1 {k})))\n" for k in range(n))


def colours_and_lights(n: int) -> str:
    return "".join(f"c c{k} 0.5 {k % 360} 0.8;\nl l{k} 0.5 {k % 7} 1 2;\n" for k in range(n))


STEPS = ("parse", "compile", "flatten", "write")
NOISE_S = 0.02


def step_times(text: str) -> list[float]:
    """Seconds of each of STEPS for one frame of ``text`` (the garbage of the run before
    collected first, so that no step pays for it)."""
    gc.collect()
    t0 = time.process_time()
    scene = parse_text(text, "scale.ufo", search_path=[])
    t1 = time.process_time()
    anim = CompiledScene(scene)
    t2 = time.process_time()
    frame = anim.frame(0.5)
    t3 = time.process_time()
    write_frame(frame)
    t4 = time.process_time()
    return [t1 - t0, t2 - t1, t3 - t2, t4 - t3]


def ratios(shape: Callable[[int], str], n: int) -> dict[str, float]:
    """Each step's best time at 4n over its best at n (steps too quick to judge left out)."""
    small, big = shape(n), shape(4 * n)
    step_times(small)  # warm up: lark's tables, numpy's first calls
    t_small, t_big = [], []
    for _ in range(3):
        t_small.append(step_times(small))
        t_big.append(step_times(big))
    best_small, best_big = (list(map(min, zip(*ts, strict=True))) for ts in (t_small, t_big))
    return {step: b / s for step, s, b in zip(STEPS, best_small, best_big, strict=True)
            if b > NOISE_S}


@pytest.mark.slow
@pytest.mark.parametrize(("shape", "n"), [
    (mapplys, 4000), (moves, 3000), (instances, 4000), (array, 20000), (mdefs, 4000),
    (colours_and_lights, 4000),
])
def test_four_times_the_shape_takes_at_most_six_times_as_long(shape, n):
    got = ratios(shape, n)
    assert got and max(got.values()) <= MAX_RATIO, got
