"""Simulate the step experiment of a configuration file and print its metrics.

Run from the repository root:  python examples/step_response.py [CONFIG]
(default: examples/my_joint.toml, the configuration of the README's tour).
"""

from __future__ import annotations

import sys
from pathlib import Path

import hydroact as h


def main(config: str) -> None:
    """Print the step metrics of ``config`` (a TOML file or a preset name) in readable units.

    Parameters
    ----------
    config : str
        A TOML file or a bundled preset name.
    """
    act, experiments = h.load_config(config)
    step = experiments["step"]
    result = h.simulate(act, step)
    m = result.metrics()
    print(f"{act.name}: {step.amplitude * 1e3:g} mm step, {step.duration * 1e3:g} ms simulated")
    print(f"rise time (10-90 %): {m['rise_time'] * 1e3:.3f} ms")
    print(f"overshoot: {m['overshoot']:.2f} %")
    print(f"peak pressure, chamber 1: {m['peak_pressure_1'] / 1e6:.3f} MPa")
    print(f"energy from the supply: {m['energy_supply']:.4f} J")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else str(Path(__file__).with_name("my_joint.toml")))
