"""``ugstar``: raise a pyramid on every face of a polyhedron (the UNIGRAFIX filter of the report's
Appendix A octahedron scene).

    ugstar -h HEIGHT [file]

Reads a polyhedron as UFO text (top-level ``v`` and ``f`` statements; ``file`` or standard input)
and replaces every face by a pyramid on it: the apex is HEIGHT from the face's (area) centroid
along its outward unit normal, and each edge of the face makes a triangle with the apex. Prints
the new solid as UFO on standard output, so it works in shell pipelines
(``cat cube.ug | ugtrunc -t 0.5 | ugstar -h 1``) and in a bump ``mexecute``.

* ``-h 0`` prints the solid **unchanged** (not flat pyramids, whose coplanar triangles render
  badly): the report's scene grows the pyramids from 0 and shrinks them back to 0.
* A cube gives 14 vertices and 24 triangles; every triangle keeps its face's colour.
* A negative HEIGHT dents every face inward (deeper than the solid it passes through itself).

``-h`` is the height, as in the report, so help is ``--help`` only. Errors (bad options, text
that does not parse, a surface that is not a closed polyhedron) are printed as ``ugstar:
message`` on standard error, with exit status 2.
"""

from __future__ import annotations

import argparse
import sys

from ..core.engine.frame_writer import exact
from .command import ArgumentParser, finite_float, join_number_values, read_input, run
from .polyhedra import read_ufo, stellate, write_ufo

PROG = "ugstar"


def build_parser() -> ArgumentParser:
    p = ArgumentParser(
        prog=PROG, add_help=False,
        description="Raise a pyramid on every face of a polyhedron read as UFO (file or standard "
        "input); print UFO on standard output.",
    )
    p.add_argument("-h", dest="height", type=finite_float, required=True, metavar="HEIGHT",
                   help="height of each pyramid along the face's outward normal (0: the solid "
                        "unchanged; negative: dents)")
    p.add_argument("file", nargs="?", help="UFO input (default: standard input)")
    p.add_argument("--help", action="help", default=argparse.SUPPRESS,
                   help="show this help and exit")
    return p


def main(argv: list[str] | None = None) -> int:
    args_list = sys.argv[1:] if argv is None else list(argv)

    def body() -> str:
        args = build_parser().parse_args(join_number_values(args_list, ["-h"]))
        text, name, folder = read_input(args.file)
        solid = stellate(read_ufo(text, name, folder), args.height)
        head = (f"ugstar -h {exact(args.height)}: {len(solid.vertices)} vertices, "
                f"{len(solid.faces)} faces")
        return write_ufo(solid, head)

    return run(PROG, body)


if __name__ == "__main__":
    raise SystemExit(main())
