"""The independent reference implementation of the actuator model (plain Python + SciPy).

Kept under this name for the benchmarks (``import reference_numpy``); the code lives in
the ``bench/reference/`` package, whose docstring documents the public entry
``simulate_reference(actuator, experiment, rtol=..., method=...) -> ReferenceRun``.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from reference import *  # noqa: E402,F403
from reference import __all__  # noqa: E402,F401
