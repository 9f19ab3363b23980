"""Speed of the linear toolbox (not a test: prints what it measured).

Goals (issue "linear analysis"): one linearisation plus a 500-frequency Bode and output
impedance <= 5 ms warm; a 100 x 100 stability map for two controllers <= 5 s on 2 cores.

    python bench/bench_linear.py [--rounds N] [--grid N]

Every quantity is timed in interleaved rounds after a warm-up (compilation excluded), and
medians are reported, with the ratio to the goal.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numba
import numpy as np

import hydroact as h
from hydroact.linear import frequency_analysis, frequency_response, linear_model, stability_map
from hydroact.linear.frequency import output_impedance


def bode_and_impedance(act: h.Actuator, w: np.ndarray) -> None:
    """One linearisation, the closed-loop Bode data and the output impedance."""
    m = linear_model(act)
    frequency_response(m, "x_command", "x", w)
    output_impedance(m, w)


def full_analysis(act: h.Actuator, w: np.ndarray) -> None:
    """One linearisation and everything frequency_analysis gives (bandwidths, margins, modes, stiffness)."""
    frequency_analysis(linear_model(act), w)


def stability_grid(act: h.Actuator, n: int) -> None:
    stability_map(act, "controller.kp", np.linspace(50.0, 2000.0, n), "accumulators.stiffness",
                  np.geomspace(1e4, 1e8, n), ("fixed_area", "pressure_compensated"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--grid", type=int, default=100)
    args = ap.parse_args()
    act = h.Actuator()
    w = np.geomspace(1.0, 1e5, 500)
    # warm-up: compile and load caches
    bode_and_impedance(act, w)
    full_analysis(act, w)
    stability_grid(act, 5)
    t_bode, t_full, t_map = [], [], []
    for _ in range(args.rounds):
        t0 = time.perf_counter()
        for _ in range(20):
            bode_and_impedance(act, w)
        t_bode.append((time.perf_counter() - t0) / 20)
        t0 = time.perf_counter()
        for _ in range(20):
            full_analysis(act, w)
        t_full.append((time.perf_counter() - t0) / 20)
        t0 = time.perf_counter()
        stability_grid(act, args.grid)
        t_map.append(time.perf_counter() - t0)
    b, f, s = (statistics.median(x) for x in (t_bode, t_full, t_map))
    print(f"machine: {numba.get_num_threads()} numba threads; {args.rounds} interleaved rounds, medians")
    print(f"linearisation + 500-frequency Bode + impedance: {b * 1e3:.2f} ms "
          f"(goal 5 ms: {b / 5e-3:.2f} of it; fastest {min(t_bode) * 1e3:.2f} ms)")
    print(f"linearisation + full frequency analysis (bandwidths, margins, modes, stiffness): {f * 1e3:.2f} ms")
    print(f"{args.grid} x {args.grid} stability map, 2 controllers ({2 * args.grid ** 2} steady states and "
          f"eigenvalue problems): {s:.2f} s (goal 5 s: {s / 5.0:.2f} of it; fastest {min(t_map):.2f} s; "
          f"{s / (2 * args.grid ** 2) * 1e6:.0f} us per point)")


if __name__ == "__main__":
    main()
