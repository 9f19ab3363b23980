"""``hydroact paper``: reproduce the studies of Wells et al. (1990) on one actuator, into one folder.

Writes the figures (PNG), the numbers (CSV) and a self-contained ``report.html``
(figures embedded as base64 PNG, numbers in HTML tables, a short text per figure that
says what it shows and whether the paper's finding holds in our model, and why).
Every sentence that states a trend, a comparison or a cause is a checked claim
(:mod:`~hydroact.report.claims`): computed from the numbers of this run, shown only where its
rule holds on them, and written with those numbers to ``claims.json``.

One module per section (:mod:`~hydroact.report.validation`, :mod:`~hydroact.report.compliance`,
:mod:`~hydroact.report.control`, :mod:`~hydroact.report.design`, :mod:`~hydroact.report.pareto`,
:mod:`~hydroact.report.frequency`, :mod:`~hydroact.report.hardware`),
each with ``TITLE``, ``PROGRESS`` and ``build(ctx) -> html`` that computes, draws and describes
its part; :mod:`~hydroact.report.assemble` runs them in order and writes the page;
:mod:`~hydroact.report.html` holds the HTML helpers and :mod:`~hydroact.report.context` what
the sections share. Adding a section = adding a module and one line in
:data:`hydroact.report.assemble.SECTIONS`.
"""

from __future__ import annotations

from .assemble import SECTIONS, PaperReport, run_paper

__all__ = ["PaperReport", "run_paper", "SECTIONS"]
