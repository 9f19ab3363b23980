"""A small parameter sweep from Python, stored as it runs and resumable.

Run from the repository root:  python examples/stiffness_sweep.py [OUT_DIR]
(default: out/example_sweep; the folder must be new or empty).
"""

from __future__ import annotations

import sys

from hydroact.studies import plan_sweep, run_sweep


def main(out: str) -> None:
    """Sweep the stiffness of both accumulators over 6 values and print the summary and the table.

    Parameters
    ----------
    out : str
        Output folder (new or empty).
    """
    plan = plan_sweep("default", ["accumulators.stiffness=log:1e4 N/m:1e7 N/m:6"], experiments="both")
    summary = run_sweep(plan, out, quiet=True)   # a SweepSummary; summary.table is a pandas DataFrame
    print(summary.text())
    cols = ["accumulators.stiffness", "status", "step.rise_time", "disturbance.max_disturbance_force"]
    print(summary.table[cols].to_string(index=False))


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "out/example_sweep")
