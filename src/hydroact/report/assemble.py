"""The report's assembler: run the sections in order, write ``report.html`` with its header."""

from __future__ import annotations

import datetime as _dt
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from . import compliance, control, design, figures, frequency, hardware, pareto, validation
from .context import PaperContext
from .html import CSS, esc

__all__ = ["PaperReport", "run_paper", "SECTIONS"]

#: The sections, in the order of the report (a later section may use what an earlier one left in ``ctx.parts``).
SECTIONS = (
    validation,
    compliance,
    control,
    design,
    pareto,
    frequency,
    hardware,
)
#: The order the sections are built in: a section after those whose ``ctx.parts`` it reads; the frequency
#: section in the middle, so that its stability map (computed in a forked child from the start, see
#: ``frequency.prepare``) is ready when it is reached and its figures are drawn while the last sections compute.
BUILD_ORDER = (compliance, validation, control, frequency, design, pareto, hardware)


@dataclass
class PaperReport:
    """What :func:`run_paper` wrote: the report path, every file, the key numbers, the runtime [s]."""

    report: Path
    files: list[Path] = field(default_factory=list)
    numbers: dict[str, Any] = field(default_factory=dict)
    runtime: float = 0.0


def run_paper(out_dir: str | Path, preset: str = "default", quick: bool = False,
              log: Callable[[str], None] | None = None, overrides: Sequence[str] = ()) -> PaperReport:
    """Run every study on ``preset`` (a bundled preset or a TOML file) and write the report.

    Parameters
    ----------
    out_dir : str or Path
        Output folder (created).
    preset : str
        Preset name or configuration file.
    quick : bool
        Coarser grids (for tests): same figures and tables, fewer points.
    log : callable, optional
        Progress messages (default: none).
    overrides : sequence of str
        ``"KEY=VALUE"`` changes to the configuration, as ``--set``.

    Returns
    -------
    PaperReport
    """
    from .. import __version__
    from ..config import preset_names, read_config

    t_start = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cfg = read_config(preset, list(overrides))
    ctx = PaperContext(config=cfg, out=out, quick=quick, say=log or (lambda s: None))
    built: dict[Any, str] = {}
    figures.begin()
    try:
        for section in BUILD_ORDER:  # pure-Python preparations start in the background first
            if hasattr(section, "prepare"):
                section.prepare(ctx)
        for section in BUILD_ORDER:
            ctx.say(section.PROGRESS)
            built[section] = section.build(ctx)
        sections = [f"\n<h2>{number}. {section.TITLE}</h2>\n{built[section]}"
                    for number, section in enumerate(SECTIONS, start=1)]
        body = figures.embed("\n".join(sections))  # waits for the figures drawn in the background
    finally:
        figures.begin()

    act = cfg.actuator
    is_preset = str(preset) in preset_names() and not Path(str(preset)).exists()
    runtime = time.perf_counter() - t_start
    now = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    src = cfg.source or "(no source note)"
    origin = f"bundled preset <code>{esc(preset)}</code>" if is_preset else f"file <code>{esc(preset)}</code>"
    changes = ("" if not overrides else
               "\n<tr><td>changed with --set</td><td>" + esc(", ".join(overrides)) + "</td></tr>")
    head = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>hydroact: Wells et al. (1990) reproduced on {esc(act.name)}</title>
<style>{CSS}</style></head><body>
<h1>Hydraulic actuator trade-offs: Wells et al. (1990) reproduced with hydroact</h1>
<table class="meta">
<tr><td>hydroact version</td><td>{esc(__version__)}</td></tr>
<tr><td>date</td><td>{now}</td></tr>
<tr><td>actuator</td><td>{esc(act.name)} ({origin})</td></tr>
<tr><td>source of the numbers</td><td>{esc(src)}</td></tr>{changes}
<tr><td>stall force</td><td>{act.stall_force / 1e3:.3g} kN</td></tr>
<tr><td>grids</td><td>{'quick (reduced)' if quick else 'full'}</td></tr>
<tr><td>runtime</td><td>{runtime:.1f} s</td></tr>
</table>
<p>D. L. Wells, E. K. Iversen, C. C. Davis, S. C. Jacobsen, <em>An investigation of hydraulic actuator
performance trade-offs using a generic model</em>, IEEE 1990. The paper studies two questions on its
generic double-acting actuator: how intrinsic compliance (accumulators) trades command response for
disturbance tolerance, and whether independent control of the four valve areas beats a valve with fixed
area relationships. Active performance = 10-90 % rise time of a position step; passive performance = the
maximum actuator force caused by a sin² velocity disturbance at the load. The numbers in this report come
from our equations (docs/model.md), not from the paper's (unpublished) parameter values; the comparisons are
of trends, not of values. All tables are also written as CSV next to this file. Every sentence that states a
comparison, a trend or a cause is computed from those tables and shown only where its rule holds on them;
claims.json lists each with its numbers and its rule (and the wordings that did not hold).</p>
"""
    ctx.files += ctx.claims.write(out)
    report = out / "report.html"
    report.write_text(head + body + "\n</body></html>\n", encoding="utf-8")
    ctx.files.append(report)
    return PaperReport(report=report, files=ctx.files, numbers=ctx.numbers, runtime=time.perf_counter() - t_start)
