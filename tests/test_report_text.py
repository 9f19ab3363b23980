"""The paper report says only what its numbers say: no nan/inf, right plurals, consistent sentences.

Rendered (quick grids) for the cases of ``REPORT_CASES`` in tests/conftest.py: both presets,
the README's example and swept extremes that push the texts into their other branches.
"""

from __future__ import annotations

import re

import pytest

PLURAL_NOUNS = ("conditions", "points", "designs", "runs", "stiffnesses", "laws", "areas")


@pytest.fixture
def report_text(report_case: str, paper_report, page_text) -> str:
    return page_text(paper_report(report_case))


def test_no_nan_or_inf_in_the_text(report_text: str) -> None:
    for word in ("nan", "inf", "NaN", "Inf", "None"):
        hits = [m.start() for m in re.finditer(rf"\b{word}\b", report_text)]
        assert not hits, f"{word!r} in the report: ...{report_text[max(hits[0] - 80, 0):hits[0] + 40]}..."


def test_plurals_agree_with_their_counts(report_text: str) -> None:
    for noun in PLURAL_NOUNS:
        m = re.search(rf"(?<![\d.,])\b1 {noun}\b", report_text)
        assert m is None, f"'1 {noun}': ...{report_text[max(m.start() - 80, 0):m.end() + 20]}..."


def test_falls_and_rises_say_what_their_numbers_say(report_text: str) -> None:
    num = r"([-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?)"
    for m in re.finditer(rf"falls from {num} (ms|kN)\b.*? to {num} \2", report_text):
        assert float(m.group(1)) > float(m.group(3)), m.group(0)
    for m in re.finditer(rf"rises from {num} (ms|kN)\b.*? to {num} \2", report_text):
        assert float(m.group(1)) < float(m.group(3)), m.group(0)


def test_no_self_contradicting_sentences(report_text: str) -> None:
    for sentence in re.split(r"(?<=[.!?])\s", report_text):
        assert not ("mostly sees a loss" in sentence and "turns into a loss" in sentence), sentence
        assert not ("holds in our model" in sentence and "does not hold" in sentence), sentence
    # "in part" needs at least one of the four trend checks to hold
    for m in re.finditer(r"finding holds only in part here: (.*?)\.(?:\s|$)", report_text):
        misses = m.group(1).split("; ")
        assert len(misses) < 4 and not any("fewer than three" in x for x in misses), m.group(0)
    # a summary's better/same/worse counts cover the same conditions for every law
    totals = {int(a) + int(b) + int(c) + int(d or 0) for a, b, c, d in
              re.findall(r"better (\d+), same (\d+), worse (\d+)(?:, n/a (\d+))?", report_text)}
    assert len(totals) <= 1, totals


def test_unsettled_points_are_named_with_a_reason(report_text: str) -> None:
    for m in re.finditer(r"Not at rest: (\d+) points? did not come to rest", report_text):
        assert int(m.group(1)) >= 1
        tail = report_text[m.end():m.end() + 400]
        assert ":" in tail


def test_sections_appear_in_report_order(report_text: str) -> None:
    # the sections are built in another order (BUILD_ORDER); the report keeps the order of SECTIONS
    from hydroact.report import SECTIONS
    from hydroact.report.assemble import BUILD_ORDER

    assert sorted(s.__name__ for s in BUILD_ORDER) == sorted(s.__name__ for s in SECTIONS)
    at = [report_text.index(f"{n}. {s.TITLE}") for n, s in enumerate(SECTIONS, start=1)]
    assert at == sorted(at)



@pytest.mark.parametrize(("case", "kp"), [("unstable_gain", 900.0), ("default", None)])
def test_an_unstable_loop_is_described_by_its_poles_not_its_margins(case: str, kp: float | None, paper_report,
                                                                     page_text) -> None:
    """The frequency section of an unstable set point names its fastest-growing pole (checked against the
    eigenvalues of a linear model built here) and prints no margin; a stable one prints margins and no pole.
    Both cases keep the default's own accumulators, which the section linearises."""
    import numpy as np

    import hydroact as h
    from hydroact.linear import linear_model

    act = h.Actuator() if kp is None else h.Actuator().with_values(**{"controller.kp": kp})
    ev = np.linalg.eigvals(linear_model(act).matrices("closed")[0])
    growing = ev[ev.real >= 0]
    text = page_text(paper_report(case))
    section = text[text.index("Frequency domain"):]
    section = section[:section.index("Damping ratio of the least damped closed-loop mode")]
    if growing.size:
        assert kp is not None, "the default's set point must be stable"
        m = re.search(r"the closed loop is unstable about that set point: .*? the fastest growing at ([0-9.e+-]+) 1/s",
                      section)
        assert m is not None, section[:600]
        assert float(m.group(1)) == pytest.approx(float(growing.real.max()), rel=5e-3)
        assert "margin" not in section.replace("Bandwidths, margins", "")
    else:
        assert kp is None, "kp = 900 1/m must be beyond the spool's stability limit"
        assert "unstable" not in section and "phase margin" in section
