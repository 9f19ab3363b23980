"""Default tolerances (a light module: no numba, so the command line can read it cheaply).

``STUDY_RTOL`` is the loosest relative tolerance at which every metric of both experiments
stayed within 1e-3 relative of its converged value (rtol 1e-9) on the presets and 70 random
configurations (docs/model.md, "The study tolerance"; tests/test_solver_tolerance.py).
Sweeps and design studies use it by default; single simulations keep ``SIMULATION_RTOL``.
"""

from __future__ import annotations

STUDY_RTOL = 3e-5
SIMULATION_RTOL = 1e-6
