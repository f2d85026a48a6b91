"""``ugtrunc``: truncate every vertex of a polyhedron (the UNIGRAFIX filter of report §3.4.2).

    ugtrunc -t AMOUNT [file]

Reads a polyhedron as UFO text (top-level ``v`` and ``f`` statements; ``file`` or standard input)
and cuts off every vertex by the plane through the points AMOUNT/2 of the way along each of its
edges; prints the new solid as UFO on standard output, so it works in shell pipelines
(``cat cube.ug | ugtrunc -t 1 | ugstar -h 1``) and in a bump ``mexecute``.

AMOUNT is on the report's scale (semantics §20), from 0 to 1, because its §3.4.2 scene drives
``-t`` from 0 to 1 to go "from a cube into a cube octahedron":

* ``-t 0`` prints the solid unchanged; a cube at ``-t 0.5`` (each cut a quarter of the way along
  its edges) has 24 vertices and 14 faces (8 triangles and 6 octagons);
* at ``-t 1`` every edge is cut at its midpoint and the two cuts meeting there are merged into
  one vertex: a cube becomes the cuboctahedron (12 vertices, 14 faces), a tetrahedron the
  octahedron, an icosahedron or a dodecahedron the icosidodecahedron;
* an AMOUNT below 0 or above 1 is an error (the cuts of neighbouring vertices would cross).
* Faces keep their colours; the face that replaces a vertex takes the colour of the faces round
  it when they all agree. A vertex whose cut points are not on one plane (edges of different
  lengths, e.g. after ``ugstar``) gets a fan of triangles instead of one non-planar face.

Errors (bad options, text that does not parse, a surface that is not a closed polyhedron) are
printed as ``ugtrunc: message`` on standard error, with exit status 2.
"""

from __future__ import annotations

import sys

from ..core.engine.frame_writer import exact
from .command import ArgumentParser, finite_float, join_number_values, read_input, run
from .polyhedra import read_ufo, truncate, write_ufo

PROG = "ugtrunc"


def build_parser() -> ArgumentParser:
    p = ArgumentParser(
        prog=PROG,
        description="Truncate every vertex of a polyhedron read as UFO (file or standard input); "
        "print UFO on standard output.",
    )
    p.add_argument("-t", dest="amount", type=finite_float, required=True, metavar="AMOUNT",
                   help="how deep the cuts go, from 0 (the solid unchanged) to 1 (every edge "
                        "cut at its midpoint: a cube becomes the cuboctahedron); each cut is "
                        "AMOUNT/2 of the way along its edge")
    p.add_argument("file", nargs="?", help="UFO input (default: standard input)")
    return p


def main(argv: list[str] | None = None) -> int:
    args_list = sys.argv[1:] if argv is None else list(argv)

    def body() -> str:
        args = build_parser().parse_args(join_number_values(args_list, ["-t"]))
        if not 0 <= args.amount <= 1:
            raise ValueError(f"-t must be from 0 to 1, not {exact(args.amount)}")
        text, name, folder = read_input(args.file)
        solid = truncate(read_ufo(text, name, folder), args.amount)
        head = (f"ugtrunc -t {exact(args.amount)}: {len(solid.vertices)} vertices, "
                f"{len(solid.faces)} faces")
        return write_ufo(solid, head)

    return run(PROG, body)


if __name__ == "__main__":
    raise SystemExit(main())
