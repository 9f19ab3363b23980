"""The report's figures drawn in forked children: same files, placeholders filled, failures surfaced."""

from __future__ import annotations

import base64
import os
import time
from pathlib import Path

import pytest

from hydroact.report import figures
from hydroact.report.html import figure

PNG = b"\x89PNG\r\n\x1a\n" + bytes(range(256))


def write_png(path: Path, payload: bytes) -> None:
    path.write_bytes(payload)


def fail_in_child_only(path: Path, parent: int) -> None:
    if os.getpid() != parent:
        raise RuntimeError("drawing failed")
    path.write_bytes(PNG)


def hang_in_child_only(path: Path, parent: int) -> None:
    if os.getpid() != parent:
        time.sleep(60)
    path.write_bytes(PNG)


def always_fail(path: Path) -> None:
    raise ValueError("broken plot")


@pytest.fixture(autouse=True)
def clean_jobs():
    figures.begin()
    yield
    figures.begin()


def test_drawn_files_are_embedded_where_the_page_asked_for_them(tmp_path: Path) -> None:
    paths = [tmp_path / f"f{i}.png" for i in range(5)]  # more than run at once
    for i, p in enumerate(paths):
        figures.draw(p, write_png, p, PNG + bytes([i]))
    page = "\n".join(figure(p, f"figure <{i}>") for i, p in enumerate(paths))
    out = figures.embed(page)
    assert "hydroact-figure" not in out
    for i, p in enumerate(paths):
        assert p.read_bytes() == PNG + bytes([i])
        data = base64.b64encode(PNG + bytes([i])).decode("ascii")
        assert f'<img src="data:image/png;base64,{data}" alt="figure &lt;{i}&gt;">' in out
    assert not figures.pending(paths[0])


def test_a_drawing_that_fails_in_its_child_is_redone_in_place(tmp_path: Path) -> None:
    p = tmp_path / "f.png"
    figures.draw(p, fail_in_child_only, p, os.getpid())
    out = figures.embed(figure(p, "f"))
    assert p.read_bytes() == PNG and base64.b64encode(PNG).decode("ascii") in out


def test_a_drawing_that_fails_everywhere_raises_its_error(tmp_path: Path) -> None:
    p = tmp_path / "f.png"
    figures.draw(p, always_fail, p)
    with pytest.raises(ValueError, match="broken plot"):
        figures.embed(figure(p, "f"))


def test_a_drawing_that_hangs_is_killed_and_redone_in_place(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(figures, "CHILD_TIMEOUT", 0.5)
    p = tmp_path / "f.png"
    t0 = time.monotonic()
    figures.draw(p, hang_in_child_only, p, os.getpid())
    out = figures.embed(figure(p, "f"))
    assert time.monotonic() - t0 < 30.0 and p.read_bytes() == PNG and "hydroact-figure" not in out


def where_computed(parent: int, fail_in_child: bool = False) -> tuple[str, list[float]]:
    if os.getpid() != parent and fail_in_child:
        raise RuntimeError("computation failed")
    return ("child" if os.getpid() != parent else "parent"), [0.1 * i for i in range(1000)]


def test_a_computation_runs_in_a_child_and_its_value_comes_back_whole() -> None:
    import tempfile

    before = {p.name for p in Path(tempfile.gettempdir()).glob("hydroact-report-*")}
    job = figures.compute(where_computed, os.getpid())
    where, value = job.result()
    assert where == ("child" if hasattr(os, "fork") else "parent") and value == [0.1 * i for i in range(1000)]
    assert job.result() is job.result()  # read once
    assert {p.name for p in Path(tempfile.gettempdir()).glob("hydroact-report-*")} <= before  # file removed


def test_a_computation_that_fails_in_its_child_is_redone_in_place_and_one_failing_everywhere_raises() -> None:
    where, _ = figures.compute(where_computed, os.getpid(), fail_in_child=True).result()
    assert where == "parent"
    job = figures.compute(always_fail, Path("unused"))
    with pytest.raises(ValueError, match="broken plot"):
        job.result()


def test_place_subplots_puts_margins_and_gaps_in_inches() -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from hydroact.plotting import place_subplots

    fig = Figure(figsize=(10.0, 5.0))
    FigureCanvasAgg(fig)
    ax = fig.subplots(2, 3)
    place_subplots(fig, left=1.0, right=0.5, bottom=0.6, top=0.4, wspace=0.3, hspace=0.2)
    box = [[a.get_position() for a in row] for row in ax]
    # three columns share 10 - 1 - 0.5 - 2 * 0.3 = 7.9 in, two rows 5 - 0.6 - 0.4 - 0.2 = 3.8 in
    assert box[0][0].x0 * 10 == pytest.approx(1.0) and box[0][2].x1 * 10 == pytest.approx(9.5)
    assert (box[0][1].x0 - box[0][0].x1) * 10 == pytest.approx(0.3)
    assert box[0][1].width * 10 == pytest.approx(7.9 / 3)
    assert box[1][0].y0 * 5 == pytest.approx(0.6) and box[0][0].y1 * 5 == pytest.approx(4.6)
    assert (box[0][0].y0 - box[1][0].y1) * 5 == pytest.approx(0.2)


def _log_figure(compact: bool, labels: bool, x: tuple[float, float] = (0.03, 2e3)):
    """A log-log figure with minor gridlines, rendered; with its minor ticks compacted or as matplotlib draws them."""
    import numpy as np
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from hydroact.plotting import compact_log_ticks

    fig = Figure(figsize=(4.0, 3.0))
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    ax.loglog(list(x), [1e-2, 5e4])
    ax.grid(True, which="both", alpha=0.3)
    ax.tick_params(labelbottom=labels, labelleft=labels)
    if compact:
        compact_log_ticks(fig)
    fig.canvas.draw()
    return fig, ax, np.asarray(fig.canvas.buffer_rgba()).astype(int)


def test_compact_log_ticks_draws_the_pixels_of_matplotlibs_minor_ticks() -> None:
    import numpy as np
    from matplotlib.ticker import NullLocator

    _, ax, compact = _log_figure(True, labels=False)
    _, _, reference = _log_figure(False, labels=False)
    assert isinstance(ax.xaxis.get_minor_locator(), NullLocator)  # no Tick objects any more
    assert np.abs(compact - reference).max() <= 8  # minor marks and gridlines where matplotlib puts them


def test_compact_log_ticks_labels_decades_in_plain_text_and_keeps_labelled_minor_ticks() -> None:
    from matplotlib.ticker import NullLocator

    fig, ax, _ = _log_figure(True, labels=True)
    texts = {t.get_text() for t in ax.get_xticklabels() + ax.get_yticklabels()}
    assert {"10\u207b\u00b9", "10\u2070", "10\u00b3", "10\u207b\u00b2", "10\u2074"} <= texts
    assert not any("$" in t for t in texts)
    # less than a decade: matplotlib labels minor ticks (3 x 10^1 ...), which stay as they are
    fig, ax, _ = _log_figure(True, labels=True, x=(12.0, 80.0))
    assert not isinstance(ax.xaxis.get_minor_locator(), NullLocator)
    assert any(t.get_text() for t in ax.xaxis.get_minorticklabels())
