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


# --- the report's figures say what their numbers say: readable axes, visible groups, marked stops and points ---

def _inside(fig, artist) -> bool:
    """Whether ``artist``'s drawn extent lies inside the figure (nothing clipped at its edges)."""
    fig.canvas.draw()
    box = artist.get_window_extent(fig.canvas.get_renderer())
    w, h = fig.canvas.get_width_height()
    return box.x0 >= -0.5 and box.y0 >= -0.5 and box.x1 <= w + 0.5 and box.y1 <= h + 0.5


def _pareto_table():
    import numpy as np
    import pandas as pd

    rows = []
    for area in (0.5, 1.0, 2.0):
        for n, k in enumerate(np.geomspace(1e4, 1e8, 9)):
            # a trade-off of a few ms and kN (as on the presets): rise falls, force rises with stiffness
            rows.append({"stiffness": k, "area": area, "rise_time": 0.0272 + 0.004 / (1 + n) / area,
                         "max_disturbance_force": 8e3 + 400 * n * area, "settled": True})
    df = pd.DataFrame(rows)
    from hydroact.studies.pareto import pareto_front

    df["pareto"] = pareto_front(df[["rise_time", "max_disturbance_force"]].to_numpy())
    return df


def test_pareto_rise_axis_has_readable_ticks_and_the_front_keeps_its_groups_colours(tmp_path: Path) -> None:
    import numpy as np
    from matplotlib.colors import to_rgba

    from hydroact.studies.pareto import plot_pareto

    df = _pareto_table()
    fig = plot_pareto(df, "stiffness", "area", tmp_path / "p.png")
    ax = fig.axes[0]
    fig.canvas.draw()
    labels = [t.get_text() for t in ax.get_xticklabels() if t.get_text() and t.get_visible()]
    assert len(labels) >= 4, labels  # not one lone "30" on a log axis over 27..33 ms
    front = df[df.pareto].sort_values("rise_time")
    dots = [c for c in ax.collections if len(c.get_offsets()) == len(front)]
    assert dots, "front markers missing"
    faces = dots[0].get_facecolors()
    line_colour = {float(a): to_rgba(line.get_color()) for line, a in zip(ax.get_lines(), sorted(df.area.unique()))}
    for face, area in zip(faces, front.area):
        assert np.allclose(face, line_colour[float(area)]), "a front point does not show its group's colour"
    # the numbers beside the front points do not sit on each other
    texts = [t for t in ax.texts if t.get_text().isdigit()]
    boxes = [t.get_window_extent(fig.canvas.get_renderer()) for t in texts]
    assert texts and all(not a.overlaps(b) for i, a in enumerate(boxes) for b in boxes[i + 1:])
    assert (tmp_path / "p.png").stat().st_size > 0


def test_compliance_figure_hatches_exactly_the_stiffnesses_on_a_stop() -> None:
    import numpy as np
    import pandas as pd

    from hydroact.studies.compliance import plot_compliance

    k = np.geomspace(1e4, 1e8, 9)
    travel_step = np.array([1.0001, 1.0, 0.9995, 0.5, 0.2, 0.1, 0.05, 0.02, 0.01])  # the first three on the stop
    travel_dist = np.array([1.0, 0.99, 1.0, 0.4, 0.2, 0.1, 0.05, 0.02, 0.01])  # the first and the third
    df = pd.DataFrame({"stiffness": np.append(k, np.inf), "rigid": [False] * 9 + [True],
                       "rise_time": np.linspace(0.03, 0.027, 10), "max_disturbance_force": np.linspace(8e3, 1.2e4, 10),
                       "accumulator_travel_step": np.append(travel_step, np.nan),
                       "accumulator_travel_disturbance": np.append(travel_dist, np.nan), "settled": True})
    fig = plot_compliance(df)
    for ax, expect in zip(fig.axes[:2], ([0, 1, 2], [0, 2])):
        spans = [p for p in ax.patches if p.get_hatch() == "//"]
        xs = [p.get_path().transformed(p.get_patch_transform()).vertices[:, 0] for p in spans]  # data x of each span
        covered = [i for i, kk in enumerate(k) if any(v.min() <= kk <= v.max() for v in xs)]
        assert covered == expect, (covered, expect)
        legend = ax.get_legend()
        assert legend is not None and _inside(fig, legend)


def test_stability_map_marks_the_point_and_its_colour_bar_label_is_not_clipped() -> None:
    import numpy as np

    from hydroact.linear.plots import plot_stability_map
    from hydroact.linear.stability import StabilityMap

    x, y = np.geomspace(20, 2000, 6), np.geomspace(1e4, 1e8, 5)
    mr = np.fromfunction(lambda c, i, j: i - 3.5 + 0 * j + 0 * c, (1, 6, 5))  # unstable beyond the 4th kp
    smap = StabilityMap("controller.kp", "accumulators.stiffness", x, y, ("fixed_area",), mr, -mr / 20,
                        np.full(mr.shape, None, dtype=object), "1/m", "N/m")
    fig = plot_stability_map(smap, mark=(200.0, 2e5), mark_label="this actuator")
    ax = fig.axes[0]
    stars = [line for line in ax.get_lines() if line.get_marker() == "*"]
    assert len(stars) == 1 and np.allclose(stars[0].get_xydata(), [[200.0, 2e5]])
    bar = fig.axes[-1]
    assert bar.get_ylabel() and _inside(fig, bar.yaxis.label)
    assert _inside(fig, fig._suptitle)
