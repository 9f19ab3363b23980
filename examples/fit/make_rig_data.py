"""Generate the synthetic "rig" data sets of examples/fit/ (run from the repository root).

    python examples/fit/make_rig_data.py

The responses come from the independent SciPy reference implementation in bench/reference/
(its public entry ``simulate_reference(actuator, experiment, rtol=...)``), not from
hydroact's compiled core, for a documented "true"
actuator that differs from the bundled ``default`` preset in five parameters:

    fluid.bulk_modulus            0.9 GPa   (preset 1.2 GPa: entrained air)
    piston.viscous_friction       250 N s/m (preset 100: tight seals)
    valves.discharge_coefficient  0.62      (preset 0.67)
    servovalve.time_constant      4 ms      (preset 3 ms)
    accumulators.stiffness        3e5 N/m   (preset 2e5 N/m)

Everything else is the preset. The "measurements" add what a real rig adds and the
fitted model does not have: a first-order position-sensor lag (1 ms), white sensor
noise (5 um on position, 0.2 bar on pressures), 12-bit pressure transducers over
0-250 bar gauge (0.061 bar steps), sampling at 1 kHz. The commanded position is logged
as the controller saw it.

Files:
    rig_step_rigid.csv      5 mm step, no accumulators (rigid chambers); units in the header,
                            absolute pressures
    rig_step_acc.csv        5 mm step, with both accumulators; gauge pressures in bar, time in
                            ms, units and the gauge-to-absolute offset in rig_step_acc.csv.toml
    rig_step_acc_8mm.csv    8 mm step with accumulators: held out for validation
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import hydroact

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1] / "bench"))
from reference import simulate_reference  # noqa: E402  (the independent reference, bench/reference/)

TRUE_VALUES = {
    "fluid.bulk_modulus": 0.9e9,
    "piston.viscous_friction": 250.0,
    "valves.discharge_coefficient": 0.62,
    "servovalve.time_constant": 4.0e-3,
    "accumulators.stiffness": 3.0e5,
}
SAMPLE_TIME = 1e-3        # 1 kHz logging
FINE = 1e-4               # reference output grid for the sensor lag
SENSOR_LAG = 1e-3         # position sensor time constant [s]
NOISE_X = 5e-6            # [m]
NOISE_P = 0.2e5           # [Pa]
P_STEP = 250e5 / 4096     # 12-bit over 0-250 bar [Pa]
AMBIENT = 101325.0


def true_actuator(accumulators: bool) -> hydroact.Actuator:
    """The documented truth, with or without both accumulators."""
    act = hydroact.Actuator(name="true rig").with_values(**TRUE_VALUES)
    return act if accumulators else act.replace(accumulator_1=None, accumulator_2=None)


def clean_signals(act: hydroact.Actuator, amplitude: float, duration: float = 0.25) -> dict[str, np.ndarray]:
    """Reference response to a step at 20 ms, position through the sensor lag, sampled at 1 kHz [SI]."""
    exp = hydroact.Step(amplitude=amplitude, start_time=0.02, duration=duration, sample_time=FINE)
    run = simulate_reference(act, exp, rtol=1e-8)
    t, x = np.asarray(run.t), np.asarray(run["x"])
    # first-order sensor, settled at t = 0, exact for x linear over each 0.1 ms step:
    # s[k] = x[k] - (x[k] - x[k-1]) tau/h (1 - e^(-h/tau)) - e^(-h/tau) (x[k-1] - s[k-1])
    lagged = np.empty_like(x)
    lagged[0] = x[0]
    e = np.exp(-FINE / SENSOR_LAG)
    slope_gain = SENSOR_LAG / FINE * (1.0 - e)
    for k in range(1, x.size):
        lagged[k] = x[k] - (x[k] - x[k - 1]) * slope_gain - e * (x[k - 1] - lagged[k - 1])
    idx = np.arange(0, t.size, round(SAMPLE_TIME / FINE))
    return {"t": t[idx], "x_command": np.asarray(run["x_command"])[idx], "x": lagged[idx],
            "p1": np.asarray(run["p1"])[idx], "p2": np.asarray(run["p2"])[idx]}


def add_sensor_noise(clean: dict[str, np.ndarray], seed: int) -> dict[str, np.ndarray]:
    """White noise on every channel, pressures through a 12-bit gauge transducer [SI, absolute]."""
    rng = np.random.default_rng(seed)
    out = {"t": clean["t"], "x_command": clean["x_command"],
           "x": clean["x"] + rng.normal(0.0, NOISE_X, clean["t"].size)}
    for p in ("p1", "p2"):
        gauge = clean[p] - AMBIENT + rng.normal(0.0, NOISE_P, clean["t"].size)
        out[p] = np.round(gauge / P_STEP) * P_STEP + AMBIENT
    return out


def measure(act: hydroact.Actuator, amplitude: float, seed: int) -> dict[str, np.ndarray]:
    """Sampled, lagged, noisy, quantised measurements of a step at 20 ms [SI, absolute]."""
    return add_sensor_noise(clean_signals(act, amplitude), seed)


def write(path: Path, m: dict[str, np.ndarray], header: list[str], scale: list[float], offset: list[float],
          comment: str) -> None:
    cols = [(m[k] - off) / sc for k, sc, off in zip(("t", "x_command", "x", "p1", "p2"), scale, offset)]
    with path.open("w", encoding="utf-8") as fh:
        fh.write(f"# {comment}\n")
        fh.write(",".join(header) + "\n")
        for row in zip(*cols):
            fh.write(",".join(f"{v:.6g}" for v in row) + "\n")


def main() -> None:
    rigid = measure(true_actuator(False), 5e-3, seed=1)
    write(HERE / "rig_step_rigid.csv", rigid, ["t [s]", "x_command [mm]", "x [mm]", "p1 [bar]", "p2 [bar]"],
          [1.0, 1e-3, 1e-3, 1e5, 1e5], [0.0] * 5,
          "synthetic rig: 5 mm step, rigid chambers; absolute pressures (examples/fit/make_rig_data.py)")
    acc = measure(true_actuator(True), 5e-3, seed=2)
    write(HERE / "rig_step_acc.csv", acc, ["time", "position command", "position", "pressure 1", "pressure 2"],
          [1e-3, 1e-3, 1e-3, 1e5, 1e5], [0.0, 0.0, 0.0, AMBIENT, AMBIENT],
          "synthetic rig: 5 mm step with accumulators; gauge pressures; units in rig_step_acc.csv.toml")
    val = measure(true_actuator(True), 8e-3, seed=3)
    write(HERE / "rig_step_acc_8mm.csv", val, ["t [s]", "x_command [mm]", "x [mm]", "p1 [bar]", "p2 [bar]"],
          [1.0, 1e-3, 1e-3, 1e5, 1e5], [0.0] * 5,
          "synthetic rig: 8 mm step with accumulators (validation); absolute pressures")


if __name__ == "__main__":
    main()
