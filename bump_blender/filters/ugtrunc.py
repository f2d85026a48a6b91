"""``ugtrunc``: truncate every vertex of a polyhedron (the UNIGRAFIX filter of report §3.4.2).

    ugtrunc -t FRACTION [file]

Reads a polyhedron as UFO text (top-level ``v`` and ``f`` statements; ``file`` or standard input)
and cuts off every vertex by the plane through the points FRACTION of the way along each of its
edges; prints the new solid as UFO on standard output, so it works in shell pipelines
(``cat cube.ug | ugtrunc -t 0.5 | ugstar -h 1``) and in a bump ``mexecute``.

* ``-t 0`` prints the solid unchanged; a cube at ``-t 0.25`` has 24 vertices and 14 faces (8
  triangles and 6 octagons); at ``-t 0.5`` the points from both ends of every edge meet and are
  merged: a cube becomes the cuboctahedron (12 vertices, 14 faces), a tetrahedron the
  octahedron, an icosahedron or a dodecahedron the icosidodecahedron.
* FRACTION above 0.5 is **clamped to 0.5** (the cuts of neighbouring vertices would cross). The
  report's own example passes ``-t`` from 0 to 1 because its ugtrunc measured to the edge's
  midpoint; with ours that scene reaches the cuboctahedron halfway and dwells there. A negative
  FRACTION is an error.
* Faces keep their colours; the face that replaces a vertex takes the colour of the faces round
  it when they all agree. A vertex whose cut points are not on one plane (edges of different
  lengths, e.g. after ``ugstar``) gets a fan of triangles instead of one non-planar face.

Errors (bad options, text that does not parse, a surface that is not a closed polyhedron) are
printed as ``ugtrunc: message`` on standard error, with exit status 2.
"""

from __future__ import annotations

import sys

from ..core.writer import exact
from .polyhedra import (
    ArgumentParser,
    finite_float,
    join_number_values,
    read_input,
    read_ufo,
    run,
    truncate,
    write_ufo,
)

PROG = "ugtrunc"
MAX_FRACTION = 0.5


def build_parser() -> ArgumentParser:
    p = ArgumentParser(
        prog=PROG,
        description="Truncate every vertex of a polyhedron read as UFO (file or standard input); "
        "print UFO on standard output.",
    )
    p.add_argument("-t", dest="fraction", type=finite_float, required=True, metavar="FRACTION",
                   help="how far along each edge the cut goes: 0 (nothing) … 0.5 (edge "
                        "midpoints); larger values are taken as 0.5")
    p.add_argument("file", nargs="?", help="UFO input (default: standard input)")
    return p


def main(argv: list[str] | None = None) -> int:
    args_list = sys.argv[1:] if argv is None else list(argv)

    def body() -> str:
        args = build_parser().parse_args(join_number_values(args_list, ["-t"]))
        if args.fraction < 0:
            raise ValueError(f"-t must be 0 or more, not {exact(args.fraction)}")
        fraction = min(args.fraction, MAX_FRACTION)
        text, name, folder = read_input(args.file)
        solid = truncate(read_ufo(text, name, folder), fraction)
        head = (f"ugtrunc -t {exact(fraction)}: {len(solid.vertices)} vertices, "
                f"{len(solid.faces)} faces")
        return write_ufo(solid, head)

    return run(PROG, body)


if __name__ == "__main__":
    raise SystemExit(main())
