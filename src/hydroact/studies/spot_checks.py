"""Convergence spot checks of a sweep: a random sample of its points rerun at a tenth of the tolerance.

A sweep runs at the study tolerance (:data:`hydroact.solver.tolerances.STUDY_RTOL`), chosen
so that every metric stays within 1e-3 of its converged value on the presets and a random
sample of configurations. A sweep may reach parameter values none of those had; the spot
check measures, on a sample of its own points, how much each metric changes when the
tolerance is cut tenfold (:func:`hydroact.simulate.check_convergence`), so a table whose
tolerance was too loose for its parameter range says so.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .grid import apply_point
from .sweep import SweepPlan

__all__ = ["CONVERGENCE_FILE", "WARN_ABOVE", "spot_check"]

CONVERGENCE_FILE = "convergence.csv"
WARN_ABOVE = 1e-3  # relative metric change above which the sweep's tolerance is called too loose


def spot_check(plan: SweepPlan, n: int, seed: int = 0, factor: float = 0.1) -> pd.DataFrame:
    """Rerun ``n`` random points of ``plan`` at ``factor`` times its tolerance; the metrics' changes.

    Parameters
    ----------
    plan : SweepPlan
        The sweep (its configuration, points, experiments and ``rtol``).
    n : int
        Number of points checked (all of them if the sweep has fewer).
    seed : int
        Seed of the choice of points.
    factor : float
        Tolerance of the check run relative to the sweep's (0 < factor < 1).

    Returns
    -------
    pandas.DataFrame
        One row per point and experiment: ``point`` (its row in the sweep's table), the
        swept values (SI), ``experiment``, ``max_change`` (largest relative change of any
        metric, :func:`hydroact.simulate.metric_changes`), ``worst_metric`` and ``error``
        (why the point could not be checked; empty otherwise, ``max_change`` then NaN).
    """
    from ..simulate import Rodas4, check_convergence

    if n < 1:
        raise ValueError(f"spot_check: n must be >= 1, got {n}")
    rng = np.random.default_rng(seed)
    chosen = np.sort(rng.choice(plan.n_points, size=min(n, plan.n_points), replace=False))
    solver = Rodas4(rtol=plan.rtol)
    integer_keys = [s.key for s in plan.specs if s.integer]
    rows: list[dict[str, object]] = []
    for i in chosen:
        values = {k: float(plan.points[i, j]) for j, k in enumerate(plan.keys)}
        try:
            act, exps = apply_point(plan.config, plan.keys, plan.points[i], integer_keys, plan.experiments)
        except Exception as exc:  # a non-physical sampled value: the sweep reports it as failed too
            rows += [{"point": int(i), **values, "experiment": name, "max_change": math.nan, "worst_metric": "",
                      "error": f"parameters: {exc}"} for name in plan.experiments]
            continue
        for name in plan.experiments:
            try:
                c = check_convergence(act, exps[name], solver, factor)
                rows.append({"point": int(i), **values, "experiment": name, "max_change": c.max_change,
                             "worst_metric": c.worst, "error": ""})
            except Exception as exc:  # a run that fails is reported with its reason, never as a change
                rows.append({"point": int(i), **values, "experiment": name, "max_change": math.nan,
                             "worst_metric": "", "error": " ".join(str(exc).split())})
    return pd.DataFrame(rows)
