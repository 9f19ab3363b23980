"""The fit names strongly correlated pairs of estimates (|r| above a stated threshold).

A -0.99 correlation printed beside "every combination identifiable" reads as a contradiction:
the singular values of the normalised Jacobian can all be above the identifiability limits
while two estimates still trade off against each other. The bulk modulus and the two dead
volumes of rigid chambers are such a case (the compliance is ``V / beta``; only the swept part of
``V`` tells them apart), the discharge coefficient and the servovalve time constant are not.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from hydroact.cli import main
from hydroact.fit.quality import STRONG_CORRELATION, correlated_pairs

ROOT = Path(__file__).resolve().parents[1]
RIGID = ["--preset", "default", "--data", str(ROOT / "examples/fit/rig_step_rigid.csv"),
         "--set", "accumulator_1.present=false", "--set", "accumulator_2.present=false", "--lag", "x=1 ms"]


def test_correlated_pairs_by_hand() -> None:
    nan = math.nan
    corr = np.array([[1.0, -0.99, 0.2, nan],
                     [-0.99, 1.0, 0.96, nan],
                     [0.2, 0.96, 1.0, nan],
                     [nan, nan, nan, nan]])
    assert correlated_pairs(["a", "b", "c", "d"], corr) == [("a", "b", -0.99), ("b", "c", 0.96)]
    assert correlated_pairs(["a", "b", "c", "d"], corr, threshold=0.97) == [("a", "b", -0.99)]
    assert correlated_pairs(["a", "b"], np.array([[1.0, 0.95], [0.95, 1.0]])) == []  # strictly above
    assert STRONG_CORRELATION == 0.95


def _fit(free: list[str], capsys: pytest.CaptureFixture[str]) -> dict:
    capsys.readouterr()
    assert main(["fit", *RIGID, *(a for f in free for a in ("--free", f)), "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_the_fit_names_each_strongly_correlated_pair(capsys: pytest.CaptureFixture[str]) -> None:
    report = _fit(["fluid.bulk_modulus=0.3 GPa:1.2 GPa:3 GPa:log", "chamber_1.dead_volume=1 cm^3:5 cm^3:20 cm^3:log",
                   "chamber_2.dead_volume=1 cm^3:5 cm^3:20 cm^3:log"], capsys)
    names, matrix = report["correlation"]["names"], report["correlation"]["matrix"]
    named = [w for w in report["warnings"] if w.startswith("strongly correlated: ")]
    expected = [(names[i], names[j], matrix[i][j]) for i in range(3) for j in range(i + 1, 3)
                if abs(matrix[i][j]) > 0.95]
    assert len(expected) == 3  # all three pairs: the case this test is for
    assert len(named) == len(expected)
    for a, b, r in expected:
        assert any(f"{a} and {b} (r = {r:+.3f}," in w for w in named), (a, b, r, named)
    assert not any(w.startswith(("not identifiable", "poorly identifiable")) for w in report["warnings"])


def test_weakly_correlated_estimates_are_not_named(capsys: pytest.CaptureFixture[str]) -> None:
    report = _fit(["valves.discharge_coefficient=0.3:0.67:0.9", "servovalve.time_constant=0.5 ms:3 ms:20 ms:log"],
                  capsys)
    r = report["correlation"]["matrix"][0][1]
    assert abs(r) < 0.9
    assert not any(w.startswith("strongly correlated") for w in report["warnings"])
