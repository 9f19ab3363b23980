"""Speed of identification: a 2-data-set, 5-parameter fit from a start 30 % off (goal: <= 10 s warm).

    python bench/bench_fit.py [--rounds 5] [--initial steady|data]

Data: the two example rig responses of examples/fit/ (5 mm steps without and with
accumulators, from the independent reference, 1 kHz). Fitted: bulk modulus, viscous
friction, discharge coefficient, servovalve time constant, accumulator stiffness, each
started 30 % off its documented true value (alternately above and below); the
position sensor's 1 ms lag is given as known (the sensor's datasheet). Both Jacobian
modes (finite-difference runs in sequence, or in parallel with ``simulate_batch``) are
timed in interleaved rounds after a warm-up; the script prints medians and the ratio.
``--initial data`` starts the runs from the state measured in the first samples (refined
with the parameters: four more coordinates per set).
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import hydroact
from hydroact.fit import FitOptions, FitSet, FreeParameter, fit, read_data

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "fit"
TRUTH = {"fluid.bulk_modulus": 0.9e9, "piston.viscous_friction": 250.0, "valves.discharge_coefficient": 0.62,
         "servovalve.time_constant": 4e-3, "accumulators.stiffness": 3e5}
BOUNDS = {"fluid.bulk_modulus": (0.3e9, 3e9, True), "piston.viscous_friction": (10.0, 2000.0, True),
          "valves.discharge_coefficient": (0.3, 0.95, False), "servovalve.time_constant": (5e-4, 2e-2, True),
          "accumulators.stiffness": (1e4, 1e7, True)}


def problem() -> tuple[list[FitSet], list[FreeParameter]]:
    """The two example data sets and the five free parameters, 30 % off."""
    base, _ = hydroact.load_config("default")
    sets = [FitSet(read_data(EXAMPLES / "rig_step_rigid.csv"), base.replace(accumulator_1=None, accumulator_2=None),
                   lags={"x": 1e-3}, name="rigid"),
            FitSet(read_data(EXAMPLES / "rig_step_acc.csv"), base, lags={"x": 1e-3}, name="accumulators")]
    free = []
    for i, (key, true) in enumerate(TRUTH.items()):
        lo, hi, log = BOUNDS[key]
        free.append(FreeParameter(key, lo, hi, true * (1.3 if i % 2 == 0 else 0.7), log=log))
    return sets, free


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--initial", choices=("steady", "data"), default="steady", help="where each run starts")
    args = ap.parse_args()
    sets, free = problem()
    modes = ("serial", "batch")
    for mode in modes:  # warm-up: compile / load the numba caches
        fit(sets, free, FitOptions(jacobian=mode, initial=args.initial))
    times: dict[str, list[float]] = {m: [] for m in modes}
    last = {}
    for _ in range(args.rounds):
        for mode in modes:
            t0 = time.perf_counter()
            last[mode] = fit(sets, free, FitOptions(jacobian=mode, initial=args.initial))
            times[mode].append(time.perf_counter() - t0)
    res = last["serial"]
    print(f"2 data sets x {res.sets[0].t.size} samples x 3 channels, 5 parameters from 30 % off, "
          f"{res.evaluations} evaluations ({res.message})")
    for p in res.parameters:
        true = TRUTH[p.key]
        inside = p.ci_low is not None and p.ci_low <= true <= p.ci_high
        print(f"  {p.name:30s} {p.value:.6g} (true {true:.6g}, start {p.start:.4g}) "
              f"95 % interval {'covers' if inside else 'MISSES'} the truth")
    for mode in modes:
        print(f"jacobian={mode:6s}: median {statistics.median(times[mode]):.2f} s, "
              f"min {min(times[mode]):.2f} s over {args.rounds} interleaved rounds")
    print(f"batch / serial (medians): {statistics.median(times['batch']) / statistics.median(times['serial']):.2f}")
    print(f"goal <= 10 s warm: {'met' if statistics.median(times['serial']) <= 10 else 'NOT met'}")


if __name__ == "__main__":
    main()
