"""The paper's compliance trade-off on the default actuator, in a few lines.

Softer accumulators make the actuator gentler (a smaller force when the load is pushed)
but slower (a longer rise time); stiffer ones the opposite (Wells et al. 1990, Figs. 4-5).

Run from the repository root:  python examples/compliance_tradeoff.py
"""

from __future__ import annotations

import hydroact as h
from hydroact.metrics import max_disturbance_force, rise_time
from hydroact.studies import with_stiffness


def main() -> None:
    """Print rise time and maximum disturbance force for a few accumulator stiffnesses."""
    act, experiments = h.load_config("default")
    # springs stiff enough to stay off the accumulators' 20 mm travel stops (softer ones rest on
    # their upper stops and turn stiff again: see the README)
    stiffnesses = [1e5, 3e5, 1e6, 1e7]
    actuators = [with_stiffness(act, k) for k in stiffnesses]
    steps = h.simulate_batch(actuators, experiments["step"])
    pulses = h.simulate_batch(actuators, experiments["disturbance"])
    print("stiffness [N/m]  rise time [ms]  max disturbance force [kN]")
    for k, s, d in zip(stiffnesses, steps.results, pulses.results):
        print(f"{k:15.3g}  {rise_time(s) * 1e3:14.3f}  {max_disturbance_force(d) / 1e3:26.3f}")


if __name__ == "__main__":
    main()
