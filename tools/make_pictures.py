#!/usr/bin/env python3
"""Make the README's pictures: ``docs/poster.png``, ``docs/styles.png`` and
``docs/examples.png``.

    python3 tools/make_pictures.py                 # all three
    python3 tools/make_pictures.py --only styles   # just the plot (no Blender needed)
    python3 tools/make_pictures.py --only contact  # the examples' contact sheet

* ``docs/poster.png``: the report's Appendix A demonstration (``examples/platonic.ufo``) at
  T = 55, rendered with ``bump-render`` (Workbench, 640x480) from ``.venv-bpy45``, which
  ``tools/bpy_env.py 45`` sets up when it is missing: the same frame as the poster of
  ``tools/main_job.py``.
* ``docs/styles.png``: the four motion styles (step, linear, cspline, bspline) on the same keys,
  computed by ``bump_blender.core.engine.styles.evaluate_many`` (the engine's own code: the report's
  four-weight formula, values beyond either end of the key list counted as zero, nothing before
  the first key, the last value held after the last key). Drawn without any plotting library:
  numpy rasterises the lines at 3x and averages down, a 5x7 pixel font writes the labels, and
  :func:`write_png` (zlib) writes the file.
* ``docs/examples.png``: every example imported with the import's defaults (and the README
  table's settings where the defaults do not show the command's frames), at its first, middle
  and last frame, in Workbench; platonic in Cycles too (``tools/contact_sheet.py``).

The plot needs numpy and this project: when the interpreter running this script lacks them, it
runs itself again with ``.venv-bpy45/bin/python`` (or ``.venv/bin/python``).
"""

from __future__ import annotations

import argparse
import itertools
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import zlib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
VENV = ROOT / ".venv-bpy45"
POSTER_T = 55

KEYS = ((0, 1), (1, 3), (2, 0.5), (3, 4), (4, 2))  # (time, value)
STYLE_COLOURS = {"step": (0.85, 0.33, 0.10), "linear": (0.20, 0.45, 0.75),
                 "cspline": (0.10, 0.60, 0.30), "bspline": (0.55, 0.25, 0.65)}
STYLE_NOTES = {"step": "step", "linear": "linear", "cspline": "cspline (catmull-rom)",
               "bspline": "bspline (uniform b-spline)"}

# 5x7 glyphs, one string of 7 rows of 5 columns each ('#' = ink); g j p q y have two
# more rows, below the line
FONT = {
    " ": ".....|.....|.....|.....|.....|.....|.....",
    "(": "...#.|..#..|.#...|.#...|.#...|..#..|...#.",
    ")": ".#...|..#..|...#.|...#.|...#.|..#..|.#...",
    "-": ".....|.....|.....|.###.|.....|.....|.....",
    ".": ".....|.....|.....|.....|.....|.##..|.##..",
    ",": ".....|.....|.....|.....|.##..|..#..|.#...",
    ":": ".....|.##..|.##..|.....|.##..|.##..|.....",
    ";": ".....|.##..|.##..|.....|.##..|..#..|.#...",
    "=": ".....|.....|#####|.....|#####|.....|.....",
    "_": ".....|.....|.....|.....|.....|.....|#####",
    "0": ".###.|#...#|#..##|#.#.#|##..#|#...#|.###.",
    "1": "..#..|.##..|..#..|..#..|..#..|..#..|.###.",
    "2": ".###.|#...#|....#|...#.|..#..|.#...|#####",
    "3": "#####|...#.|..#..|...#.|....#|#...#|.###.",
    "4": "...#.|..##.|.#.#.|#..#.|#####|...#.|...#.",
    "5": "#####|#....|####.|....#|....#|#...#|.###.",
    "6": "..##.|.#...|#....|####.|#...#|#...#|.###.",
    "7": "#####|....#|...#.|..#..|.#...|.#...|.#...",
    "8": ".###.|#...#|#...#|.###.|#...#|#...#|.###.",
    "9": ".###.|#...#|#...#|.####|....#|...#.|.##..",
    "a": ".....|.....|.###.|....#|.####|#...#|.####",
    "b": "#....|#....|#.##.|##..#|#...#|#...#|####.",
    "c": ".....|.....|.###.|#....|#....|#...#|.###.",
    "d": "....#|....#|.##.#|#..##|#...#|#...#|.####",
    "e": ".....|.....|.###.|#...#|#####|#....|.###.",
    "f": "..##.|.#..#|.#...|###..|.#...|.#...|.#...",
    "g": ".....|.....|.####|#...#|#...#|#...#|.####|....#|.###.",
    "h": "#....|#....|#.##.|##..#|#...#|#...#|#...#",
    "i": "..#..|.....|.##..|..#..|..#..|..#..|.###.",
    "j": "...#.|.....|..##.|...#.|...#.|...#.|...#.|#..#.|.##..",
    "k": "#....|#....|#..#.|#.#..|##...|#.#..|#..#.",
    "l": ".##..|..#..|..#..|..#..|..#..|..#..|.###.",
    "m": ".....|.....|##.#.|#.#.#|#.#.#|#...#|#...#",
    "n": ".....|.....|#.##.|##..#|#...#|#...#|#...#",
    "o": ".....|.....|.###.|#...#|#...#|#...#|.###.",
    "p": ".....|.....|####.|#...#|#...#|#...#|####.|#....|#....",
    "q": ".....|.....|.####|#...#|#...#|#...#|.####|....#|....#",
    "r": ".....|.....|#.##.|##..#|#....|#....|#....",
    "s": ".....|.....|.###.|#....|.###.|....#|####.",
    "t": ".#...|.#...|###..|.#...|.#...|.#..#|..##.",
    "u": ".....|.....|#...#|#...#|#...#|#..##|.##.#",
    "v": ".....|.....|#...#|#...#|#...#|.#.#.|..#..",
    "w": ".....|.....|#...#|#...#|#.#.#|#.#.#|.#.#.",
    "x": ".....|.....|#...#|.#.#.|..#..|.#.#.|#...#",
    "y": ".....|.....|#...#|#...#|#...#|#...#|.####|....#|.###.",
    "z": ".....|.....|#####|...#.|..#..|.#...|#####",
    "T": "#####|..#..|..#..|..#..|..#..|..#..|..#..",
}


def say(msg: str) -> None:
    print(f"[make_pictures] {msg}", flush=True)


# --- PNG -----------------------------------------------------------------------------------------
def write_png(path: Path, rgb) -> None:
    """Write an (h, w, 3) array of bytes (0..255) as an 8-bit RGB PNG."""
    h, w, _ = rgb.shape
    raw = b"".join(b"\x00" + rgb[y].tobytes() for y in range(h))  # filter type 0 per row

    def chunk(kind: bytes, data: bytes) -> bytes:
        return (struct.pack(">I", len(data)) + kind + data
                + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))

    png = (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
           + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.part")
    tmp.write_bytes(png)
    os.replace(tmp, path)


# --- a tiny rasteriser (supersampled) ------------------------------------------------------------
class Canvas:
    def __init__(self, width: int, height: int, scale: int = 3):
        import numpy as np

        self.np = np
        self.s = scale
        self.w, self.h = width, height
        self.px = np.ones((height * scale, width * scale, 3))

    def line(self, pts, colour, width: float = 1.0) -> None:
        """A polyline through ``pts`` (output pixel coordinates), ``width`` pixels wide."""
        np = self.np
        p = np.asarray(pts, dtype=float) * self.s
        r = width * self.s / 2
        W, H = self.w * self.s, self.h * self.s
        for (x0, y0), (x1, y1) in itertools.pairwise(p):
            if not all(np.isfinite((x0, y0, x1, y1))):
                continue
            xa, xb = int(max(min(x0, x1) - r - 1, 0)), int(min(max(x0, x1) + r + 2, W))
            ya, yb = int(max(min(y0, y1) - r - 1, 0)), int(min(max(y0, y1) + r + 2, H))
            if xa >= xb or ya >= yb:
                continue
            ys, xs = np.mgrid[ya:yb, xa:xb] + 0.5
            dx, dy = x1 - x0, y1 - y0
            seg = dx * dx + dy * dy
            t = np.clip(((xs - x0) * dx + (ys - y0) * dy) / seg, 0, 1) if seg else 0.0
            d = np.hypot(xs - (x0 + t * dx), ys - (y0 + t * dy))
            self.px[ya:yb, xa:xb][d <= r] = colour

    def disc(self, x: float, y: float, radius: float, colour) -> None:
        np = self.np
        cx, cy, r = x * self.s, y * self.s, radius * self.s
        ya, yb = int(max(cy - r - 1, 0)), int(min(cy + r + 2, self.h * self.s))
        xa, xb = int(max(cx - r - 1, 0)), int(min(cx + r + 2, self.w * self.s))
        ys, xs = np.mgrid[ya:yb, xa:xb] + 0.5
        self.px[ya:yb, xa:xb][np.hypot(xs - cx, ys - cy) <= r] = colour

    def rect(self, x0: float, y0: float, x1: float, y1: float, colour) -> None:
        s, W, H = self.s, self.w * self.s, self.h * self.s
        xa, xb = min(max(int(x0 * s), 0), W), min(max(int(x1 * s), 0), W)
        ya, yb = min(max(int(y0 * s), 0), H), min(max(int(y1 * s), 0), H)
        self.px[ya:yb, xa:xb] = colour

    def text(self, x: float, y: float, s: str, colour, size: int = 2,
             anchor: str = "left") -> None:
        """Write ``s`` with the 5x7 font, each font pixel ``size`` output pixels; (x, y) is the
        top left (anchor "left"), top centre ("centre") or top right ("right")."""
        advance = 6 * size
        width = len(s) * advance - size
        x0 = x - {"left": 0, "centre": width / 2, "right": width}[anchor]
        for k, ch in enumerate(s):
            rows = FONT[ch].split("|")
            for j, row in enumerate(rows):
                for i, c in enumerate(row):
                    if c == "#":
                        gx, gy = x0 + k * advance + i * size, y + j * size
                        self.rect(gx, gy, gx + size, gy + size, colour)

    def rgb_bytes(self):
        np = self.np
        s = self.s
        small = self.px.reshape(self.h, s, self.w, s, 3).mean(axis=(1, 3))
        return np.clip(np.round(small * 255), 0, 255).astype(np.uint8)


# --- the plot ------------------------------------------------------------------------------------
def make_styles(path: Path) -> None:
    import numpy as np

    from bump_blender.core.engine.styles import STYLES, evaluate_many

    times = np.array([k[0] for k in KEYS], dtype=float)
    values = np.array([[k[1]] for k in KEYS], dtype=float)
    t_lo, t_hi = -0.5, 5.0
    # dense samples, and each key time twice (just before it and on it), so that a step's jump
    # is drawn as one vertical line
    ts = np.sort(np.concatenate([np.linspace(t_lo, t_hi, 1101), times - 1e-9, times]))
    curves = {s: evaluate_many(s, times, values, ts)[1][:, 0] for s in STYLES}
    v_lo, v_hi = -0.5, 4.5
    assert all(np.nanmin(c) >= v_lo and np.nanmax(c) <= v_hi for c in curves.values())

    W, H = 910, 640
    cv = Canvas(W, H)
    ink, grid, faint = (0.15, 0.15, 0.15), (0.88, 0.88, 0.88), (0.55, 0.55, 0.55)
    cv.text(W / 2, 14, "the four motion styles on the same keys", ink, 3, "centre")
    cv.text(W / 2, 46, "keys (0 1) (1 3) (2 0.5) (3 4) (4 2): nothing before the first key,",
            faint, 2, "centre")
    cv.text(W / 2, 66, "the value at the last key held after it", faint, 2, "centre")
    pw, ph = 360, 200  # plot area of one panel
    for n, style in enumerate(STYLES):
        col, row = n % 2, n // 2
        ox, oy = 60 + col * (pw + 100), 130 + row * (ph + 80)

        def X(t, ox=ox):
            return ox + (np.asarray(t) - t_lo) / (t_hi - t_lo) * pw

        def Y(v, oy=oy):
            return oy + ph - (np.asarray(v) - v_lo) / (v_hi - v_lo) * ph

        for t in range(0, 6):
            cv.line([(X(t), oy), (X(t), oy + ph)], grid, 1)
            cv.text(X(t), oy + ph + 6, str(t), faint, 2, "centre")
        for v in range(0, 5):
            cv.line([(ox, Y(v)), (ox + pw, Y(v))], grid, 1)
            cv.text(ox - 8, Y(v) - 7, str(v), faint, 2, "right")
        cv.line([(ox, Y(0)), (ox + pw, Y(0))], faint, 1)
        cv.line([(ox, oy), (ox, oy + ph), (ox + pw, oy + ph)], ink, 1.5)
        c = curves[style]
        ok = ~np.isnan(c)
        cv.line(np.stack([X(ts[ok]), Y(c[ok])], axis=1), STYLE_COLOURS[style], 3)
        for t, v in KEYS:
            cv.disc(float(X(t)), float(Y(v)), 5, ink)
            cv.disc(float(X(t)), float(Y(v)), 3, (1, 1, 1))
        cv.text(ox, oy - 26, STYLE_NOTES[style], STYLE_COLOURS[style], 2)
        cv.text(ox + pw + 14, oy + ph + 6, "T", faint, 2, "left")
    write_png(path, cv.rgb_bytes())


# --- the poster ----------------------------------------------------------------------------------
def make_poster(path: Path) -> int:
    if subprocess.call([sys.executable, str(ROOT / "tools" / "bpy_env.py"), "45"]) != 0:
        return 1
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [str(VENV / "bin" / "bump-render"), str(ROOT / "examples" / "platonic.ufo"),
               str(POSTER_T), "1", "1", "-o", tmp, "--engine", "workbench",
               "--resolution", "640x480", "--quiet"]
        say("$ " + " ".join(cmd))
        code = subprocess.call(cmd, cwd=ROOT, stdout=subprocess.DEVNULL)
        if code != 0:
            return code
        path.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(Path(tmp) / "frame_0001.png", path)
    return 0


def _can_plot() -> bool:
    try:
        import numpy  # noqa: F401

        import bump_blender.core.engine.styles  # noqa: F401
    except ImportError:
        return False
    return True


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", choices=("poster", "styles", "contact"), default=None)
    args = ap.parse_args(argv)
    if args.only in (None, "contact"):
        import contact_sheet

        code = contact_sheet.main()
        if code or args.only == "contact":
            say("the contact sheet failed" if code else "wrote docs/examples.png")
            return code
    if args.only in (None, "poster"):
        code = make_poster(DOCS / "poster.png")
        if code:
            say(f"the poster failed (exit status {code})")
            return code
        say(f"wrote docs/poster.png ({(DOCS / 'poster.png').stat().st_size // 1000} KB)")
    if args.only in (None, "styles"):
        if not _can_plot():
            for venv in (VENV, ROOT / ".venv"):  # (a venv's python links to the system's)
                py = venv / "bin" / "python"
                if py.exists() and Path(sys.prefix).resolve() != venv.resolve():
                    return subprocess.call([str(py), __file__, "--only", "styles"])
            say("the plot needs numpy and this project (run tools/bpy_env.py 45 first)")
            return 1
        make_styles(DOCS / "styles.png")
        say(f"wrote docs/styles.png ({(DOCS / 'styles.png').stat().st_size // 1000} KB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
