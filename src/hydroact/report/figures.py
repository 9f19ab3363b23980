"""The report's figures drawn in forked processes while its sections go on computing.

Drawing with matplotlib (text layout, rasterising) took about 60 % of a warm ``hydroact
paper`` on one core while the other waited. :func:`draw` calls a plot function in a
child process forked at that point (it inherits the data as it is: nothing is pickled)
and returns at once; :func:`~hydroact.report.html.figure` then leaves a placeholder for
a PNG not yet written, and :func:`embed` waits for the drawings and puts the images in.
The figures are the same files, drawn by the same functions. Where ``fork`` is not
available the drawing runs in place; a drawing that fails in its child is done again in
place, so its error surfaces as usual.

Before the first fork the parent imports matplotlib and draws one small figure (text,
mathtext, a log axis) into memory: every child then inherits the loaded modules, fonts and
parser instead of each paying for them again.
"""

from __future__ import annotations

import base64
import io
import os
import signal
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = ["begin", "draw", "embed", "pending", "placeholder"]

# the drawings of the current report: PNG path -> (child pid, the call to redo if it fails)
_JOBS: dict[str, tuple[int, Callable[[], Any]]] = {}
_MAX_CHILDREN = 6  # drawing processes at once (each holds a copy-on-write image of the report)
CHILD_TIMEOUT = 120.0  # s a drawing may take before it is killed and drawn in place
_WARM = False  # matplotlib loaded and warmed in this process (see _warm_up)


def _warm_up() -> None:
    """Import matplotlib and draw one small figure (text, mathtext, log axis), once, before forking."""
    global _WARM
    if _WARM:
        return
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(2.0, 1.5))
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    ax.loglog([1.0, 1e3], [1.0, 10.0], "o-", label="$x_d$ [mm$^2$]")
    ax.legend()
    ax.set_title("warm-up")
    fig.savefig(io.BytesIO(), format="png", dpi=50)
    _WARM = True


def begin() -> None:
    """Start a report: wait for any drawing left from one that stopped early, forget it."""
    for pid, _ in _JOBS.values():
        if pid > 0:  # 0: finished (waitpid(0) would wait for any child of the process)
            _reap(pid)
    _JOBS.clear()


def _reap(pid: int) -> bool:
    """Wait for child ``pid`` up to :data:`CHILD_TIMEOUT` (then kill it); whether it exited with status 0.

    A forked child of a process with threads (numba's workers, say) could in principle
    inherit a lock held by one of them and hang: it is then killed and its figure drawn
    again in place, rather than the report waiting for ever.
    """
    deadline = time.monotonic() + CHILD_TIMEOUT
    delay = 1e-3
    try:
        while True:
            done, status = os.waitpid(pid, os.WNOHANG)
            if done:
                return os.waitstatus_to_exitcode(status) == 0
            if time.monotonic() > deadline:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
                return False
            time.sleep(delay)
            delay = min(2 * delay, 0.02)
    except ChildProcessError:
        return False


def draw(path: str | Path, plot: Callable[..., Any], *args: Any, **kwargs: Any) -> None:
    """Call ``plot(*args, **kwargs)``, which writes the PNG ``path``, in a forked child process.

    Parameters
    ----------
    path : str or Path
        The PNG file the call writes.
    plot : callable
        A plot function (its figure is not returned to the caller).
    *args : Any
        Its positional arguments.
    **kwargs : Any
        Its keyword arguments.
    """
    key = str(Path(path))
    if not hasattr(os, "fork"):
        plot(*args, **kwargs)
        return
    _warm_up()
    while sum(1 for pid, _ in _JOBS.values() if pid > 0) >= _MAX_CHILDREN:
        oldest = next(k for k, (pid, _) in _JOBS.items() if pid > 0)
        _finish(oldest)
    with warnings.catch_warnings():  # Python >= 3.12 warns about forking a process with threads
        warnings.simplefilter("ignore", DeprecationWarning)
        pid = os.fork()
    if pid == 0:  # the child: draw, write, leave without running the parent's exit handlers
        code = 1
        try:
            plot(*args, **kwargs)
            code = 0
        finally:
            os._exit(code)
    _JOBS[key] = (pid, lambda: plot(*args, **kwargs))


def _finish(key: str) -> None:
    pid, redo = _JOBS[key]
    if pid > 0 and not _reap(pid):
        redo()  # in place: an error is raised here, with its traceback
    _JOBS[key] = (0, redo)


def pending(path: str | Path) -> bool:
    """Whether the PNG ``path`` is being drawn by :func:`draw`.

    Parameters
    ----------
    path : str or Path
        A PNG file.

    Returns
    -------
    bool
    """
    return str(Path(path)) in _JOBS


def placeholder(path: str | Path, alt: str) -> str:
    """The mark :func:`embed` replaces by the ``<img>`` of ``path``.

    Parameters
    ----------
    path : str or Path
        A PNG file being drawn.
    alt : str
        The alternative text, already escaped.

    Returns
    -------
    str
    """
    return f"<!--hydroact-figure {Path(path)}|{alt}-->"


def embed(page: str) -> str:
    """Wait for every drawing and replace each placeholder in ``page`` by its embedded image.

    Parameters
    ----------
    page : str
        The report's HTML.

    Returns
    -------
    str
        The HTML with the images.
    """
    for key in list(_JOBS):
        _finish(key)
    for key in _JOBS:
        start = f"<!--hydroact-figure {key}|"
        while start in page:
            i = page.index(start)
            j = page.index("-->", i)
            alt = page[i + len(start):j]
            data = base64.b64encode(Path(key).read_bytes()).decode("ascii")
            page = page[:i] + f'<img src="data:image/png;base64,{data}" alt="{alt}">' + page[j + 3:]
    _JOBS.clear()
    return page
