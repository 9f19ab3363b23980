"""The hardware study: spring vs gas accumulators of equal stiffness, and a pump-fed supply vs the ideal one.

Writes hardware_accumulators.csv/.png, hardware_amplitude.csv/.png and hardware_supply.csv/.png
(docs/hardware.md shows them) into a folder:

    python examples/hardware_study.py --preset hardware_joint --out hardware_study
"""

from __future__ import annotations

import argparse

from hydroact.config import read_config
from hydroact.studies.hardware import run_study


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="hardware_joint", help="bundled preset or TOML file (default hardware_joint)")
    ap.add_argument("--out", default="hardware_study", help="output folder (default hardware_study)")
    ap.add_argument("--quick", action="store_true", help="coarser grids")
    args = ap.parse_args(argv)
    cfg = read_config(args.preset)
    study = run_study(cfg.actuator, cfg.experiment("step"), cfg.experiment("disturbance"), quick=args.quick)
    for path in study.write(args.out, title=cfg.actuator.name):
        print(path)


if __name__ == "__main__":
    main()
