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
