#!/usr/bin/env python3
"""The main job: set up ``.venv`` from nothing and animate the report's planets example.

    python3 tools/main_job.py

writes 21 flattened UNIGRAFIX frames (T = 0, 0.05 … 1) to ``out/planets/frame.0`` …
``out/planets/frame.20`` with the ``bump`` command. Standard library only.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def main() -> int:
    py = ROOT / ".venv" / "bin" / "python"
    if not py.exists():
        subprocess.check_call([sys.executable, "-m", "venv", str(ROOT / ".venv")])
    subprocess.check_call([str(py), "-m", "pip", "install", "-q", "-e", str(ROOT)])
    out = ROOT / "out" / "planets"
    cmd = [str(ROOT / ".venv" / "bin" / "bump"), str(ROOT / "examples" / "planets.ufo"),
           "0", "0.05", "21", "-p", str(out / "frame")]
    print("$ " + " ".join(cmd), flush=True)
    code = subprocess.call(cmd)
    if code == 0:
        print(f"wrote 21 frames to {out}/frame.0 … frame.20")
    return code


if __name__ == "__main__":
    sys.exit(main())
