"""Settings shared by the core tests: the Hypothesis profiles.

The core is tested in milliseconds, so the whole of tests/core runs in about a minute with the
default profile. Choose another with ``HYPOTHESIS_PROFILE=NAME``:

- ``core`` (default): 100 examples per property test unless a test asks for a multiple (the
  fuzz and differential tests scale theirs from ``settings().max_examples``), and no deadline:
  the machine is shared, and a per-example deadline only fails a test on a loaded machine (the
  fuzz harness has its own hang timer);
- ``thorough``: ten times as many examples everywhere, for a long exploration, e.g.
  ``HYPOTHESIS_PROFILE=thorough .venv/bin/pytest tests/core -m slow``;
- ``brief``: a tenth of the examples, for the lowest-versions run of tools/test_all.py, which
  asks whether the oldest numpy, lark and pyserial allowed work, not the engine's own logic
  again.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from hypothesis import HealthCheck, settings

settings.register_profile("core", max_examples=100, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("thorough", settings.get_profile("core"), max_examples=1000)
settings.register_profile("brief", settings.get_profile("core"), max_examples=10)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "core"))

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/scenegen.py, shared
