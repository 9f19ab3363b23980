"""Coverage of the 95 % intervals over many noise seeds, on the example rig problem.

    python bench/bench_fit_coverage.py [--seeds 40] [--initial steady|data] [--no-baseline]

The clean responses of the two example data sets (5 mm steps without and with
accumulators) come once from the independent SciPy reference, exactly as
examples/fit/make_rig_data.py makes them (1 ms position-sensor lag, 1 kHz). For every
seed fresh sensor noise and 12-bit pressure quantisation are added and the six
parameters (five physical ones and the sensor lag) are fitted from the preset's
values. Reported: per parameter, the share of seeds whose 95 % interval holds the
true value (binomial standard error sqrt(0.95 * 0.05 / n)), the mean estimate, the
spread of the estimates against the mean reported standard error (1 when the
reported errors are right), and the same without the sensor-lag model (all intervals
then miss: the honest result of fitting a model that lacks an effect in the data).
``--initial data`` starts every run from the state measured in the first samples
(refined with the parameters) instead of the rest state.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

import hydroact
from hydroact.fit import FitOptions, FitSet, MeasuredData, fit, parse_free

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "examples" / "fit"))
import make_rig_data as rig  # noqa: E402  (the generator of the example data)

TRUTH = dict(rig.TRUE_VALUES) | {"lag.x": rig.SENSOR_LAG}
SPECS = ["fluid.bulk_modulus=0.3 GPa:1.2 GPa:3 GPa:log", "piston.viscous_friction=10:100:2000:log",
         "valves.discharge_coefficient=0.3:0.67:0.9", "servovalve.time_constant=0.5 ms:3 ms:20 ms:log",
         "accumulators.stiffness=1e4:2e5:1e7:log", "lag.x=0.05 ms:0.5 ms:5 ms:log"]


def _data(sig: dict[str, np.ndarray], name: str) -> MeasuredData:
    return MeasuredData(name, sig["t"], {k: v for k, v in sig.items() if k != "t"})


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=40)
    ap.add_argument("--initial", choices=("steady", "data"), default="steady", help="where each run starts")
    ap.add_argument("--no-baseline", action="store_true", help="skip the fits without the sensor-lag model")
    args = ap.parse_args()
    base, _ = hydroact.load_config("default")
    rigid_base = base.replace(accumulator_1=None, accumulator_2=None)
    t0 = time.perf_counter()
    clean = [rig.clean_signals(rig.true_actuator(False), 5e-3), rig.clean_signals(rig.true_actuator(True), 5e-3)]
    print(f"reference responses: {time.perf_counter() - t0:.1f} s")
    for with_lag in (True,) if args.no_baseline else (True, False):
        specs = SPECS if with_lag else SPECS[:-1]
        free = [parse_free(s, base) for s in specs]
        est: dict[str, list[float]] = {f.key: [] for f in free}
        se: dict[str, list[float]] = {f.key: [] for f in free}
        hits = dict.fromkeys(est, 0)
        fit_times = []
        for seed in range(args.seeds):
            sets = [FitSet(_data(rig.add_sensor_noise(clean[0], 1000 + seed), "rigid"), rigid_base, name="rigid"),
                    FitSet(_data(rig.add_sensor_noise(clean[1], 2000 + seed), "acc"), base, name="acc")]
            t1 = time.perf_counter()
            res = fit(sets, free, FitOptions(initial=args.initial))
            fit_times.append(time.perf_counter() - t1)
            for p in res.parameters:
                true = TRUTH[p.key]
                est[p.key].append(p.value)
                se[p.key].append(math.nan if p.stderr is None else p.stderr)
                hits[p.key] += int(p.ci_low is not None and p.ci_low <= true <= p.ci_high)
        n = args.seeds
        print(f"\n{'with' if with_lag else 'WITHOUT'} the sensor-lag model, --initial {args.initial}: {n} seeds, "
              f"median fit {np.median(fit_times):.2f} s; binomial s.e. of 95 % {math.sqrt(0.95 * 0.05 / n):.3f}")
        print(f"  {'parameter':30s} {'coverage':>9s} {'true':>11s} {'mean est.':>11s} {'sd/se':>6s}")
        for key in est:
            v, s = np.array(est[key]), np.array(se[key])
            ratio = float(np.std(v, ddof=1) / np.nanmean(s))
            print(f"  {key:30s} {hits[key] / n:9.3f} {TRUTH[key]:11.5g} {v.mean():11.5g} {ratio:6.2f}")


if __name__ == "__main__":
    main()
