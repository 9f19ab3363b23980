"""Agreement table: hydroact (compiled Rodas4) against the independent reference (SciPy).

Run:  python bench/reference_agreement.py [--hy-rtol 1e-9] [--ref-rtol 1e-10] [--method LSODA] [--hardware]

For every case of bench/reference_sample.py (``--hardware``: of
bench/reference_hardware_sample.py, the mixed hardware configurations) prints the largest relative difference of
the metrics and the largest difference of the trajectories in units of each state's
typical size (1 cm, 0.1 m/s, 1 MPa, an accumulator's range, a valve's maximum
opening; with ``--hardware`` every state of the configuration), and, as the yardstick, hydroact's own change from ``--hy-rtol`` to 100x
tighter.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np
import reference_hardware_sample
import reference_sample
from reference import ReferenceModel, simulate_reference

import hydroact as h

TIMES = ("rise_time", "settling_time", "peak_time")
SIGNALS = ("x", "v", "p1", "p2", "xa1", "xa2", "valve_s1", "valve_r2", "energy_supply")


def metric_diff(a: dict[str, float], b: dict[str, float], dt: float) -> tuple[float, str]:
    """Largest relative difference over the metrics (times quantised to the grid: at most one sample off)."""
    worst, key = 0.0, ""
    for k, va in a.items():
        if k not in b:  # a metric the reference does not define
            return math.inf, f"{k} (no reference)"
        vb = b[k]
        if math.isnan(va) and math.isnan(vb):
            continue
        if k in ("settling_time", "peak_time"):
            d = 0.0 if abs(va - vb) <= 1.0001 * dt else math.inf
        else:
            d = abs(va - vb) / max(abs(va), abs(vb), 1e-300) if va != vb else 0.0
            if k in ("overshoot", "steady_state_error") or k.startswith("energy_throttle_"):
                continue  # tiny values: reported as trajectories (and in the test with absolute floors)
        if d > worst:
            worst, key = d, k
    return worst, key


def traj_diff(a, b, scales: dict[str, float], signals: tuple[str, ...] = SIGNALS) -> tuple[float, str]:  # type: ignore[no-untyped-def]
    worst, key = 0.0, ""
    for n in signals:
        d = float(np.max(np.abs(a[n] - b[n]))) / scales[n]
        if d > worst:
            worst, key = d, n
    return worst, key


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hy-rtol", type=float, default=1e-9)
    ap.add_argument("--ref-rtol", type=float, default=1e-10)
    ap.add_argument("--method", default="LSODA")
    ap.add_argument("--hardware", action="store_true", help="the mixed hardware configurations")
    args = ap.parse_args()
    sample = reference_hardware_sample if args.hardware else reference_sample
    print(f"hydroact Rodas4 rtol {args.hy_rtol:g} vs reference {args.method} rtol {args.ref_rtol:g}; "
          f"trajectories in units of each state's typical size")
    print(f"{'case':96s} | {'metrics (worst, rel)':>34s} | {'trajectories (worst)':>26s} | "
          f"{'hydroact self':>13s} | ref s")
    for label, act, exp in sample.cases():
        hy = h.simulate(act, exp, h.Rodas4(rtol=args.hy_rtol))
        try:  # the yardstick: hydroact against itself at a hundredth of the tolerance
            hy_fine = h.simulate(act, exp, h.Rodas4(rtol=args.hy_rtol / 100))
        except h.SimulationError:  # near roundoff (rtol ~1e-12) the error test cannot be met
            hy_fine = None
        t0 = time.perf_counter()
        rf = simulate_reference(act, exp, rtol=args.ref_rtol, method=args.method)
        wall = time.perf_counter() - t0
        scales = ReferenceModel(act, exp).scales()
        signals = tuple(rf.active) if args.hardware else SIGNALS
        dm, km = metric_diff(hy.metrics(), rf.metrics(), exp.sample_time)
        dt, kt = traj_diff(hy, rf, scales, signals)
        self_txt = f"{traj_diff(hy, hy_fine, scales, signals)[0]:13.2e}" if hy_fine is not None else f"{'n/a':>13s}"
        print(f"{label[:96]:96s} | {dm:10.2e} {km:>23s} | {dt:10.2e} {kt:>15s} | {self_txt} | {wall:5.2f}")


if __name__ == "__main__":
    main()
