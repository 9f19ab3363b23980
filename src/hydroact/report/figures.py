"""The report's figures drawn, and some of its computations done, in forked processes while its sections go
on computing.

Drawing with matplotlib (text layout, rasterising) took about 60 % of a warm ``hydroact
paper`` on one core while the other waited. :func:`draw` calls a plot function in a
child process forked at that point (it inherits the data as it is: nothing is pickled)
and returns at once; :func:`~hydroact.report.html.figure` then leaves a placeholder for
a PNG not yet written, and :func:`embed` waits for the drawings and puts the images in.
The figures are the same files, drawn by the same functions. Where ``fork`` is not
available the drawing runs in place; a drawing that fails in its child is done again in
place, so its error surfaces as usual.

:func:`compute` runs a call without compiled parallel loops (a forked child must not use
the parent's OpenMP thread pool; compiled code on one thread is fine) in a child and
returns a :class:`Pending` whose ``result()`` waits for it and reads its pickled value; a
child that fails is done again in place.

Before the first fork the parent imports matplotlib and draws one small figure (text,
mathtext, a log axis) into memory: every child then inherits the loaded modules, fonts and
parser instead of each paying for them again.
"""

from __future__ import annotations

import base64
import gc
import io
import os
import pickle
import signal
import tempfile
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = ["Pending", "begin", "compute", "draw", "embed", "pending", "placeholder"]

# the drawings of the current report: PNG path -> (child pid, the call to redo if it fails)
_JOBS: dict[str, tuple[int, Callable[[], Any]]] = {}
_MAX_CHILDREN = 6  # drawing processes at once (each holds a copy-on-write image of the report)
CHILD_TIMEOUT = 120.0  # s a drawing may take before it is killed and drawn in place
_WARM = False  # matplotlib loaded and warmed in this process (see _warm_up)
_NOTHING = object()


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


def _fork(work: Callable[[], None]) -> int:
    """Run ``work()`` in a forked child, which exits with status 0 if it returned, 1 if it raised; its pid."""
    with warnings.catch_warnings():  # Python >= 3.12 warns about forking a process with threads
        warnings.simplefilter("ignore", DeprecationWarning)
        pid = os.fork()
    if pid == 0:  # the child: leave without running the parent's exit handlers
        # no garbage collection in a short-lived child: a full pass walks (and so copies) every object
        # inherited from the parent, about 0.1 s of page faults per child
        gc.disable()
        code = 1
        try:
            work()
            code = 0
        finally:
            os._exit(code)
    return pid


class Pending:
    """A call running in a forked child (see :func:`compute`); :meth:`result` waits for its value.

    Parameters
    ----------
    call : callable
        The call, without arguments; its value must pickle.
    """

    def __init__(self, call: Callable[[], Any]) -> None:
        self._call = call
        self._pid, self._path, self._value = 0, "", _NOTHING
        if not hasattr(os, "fork"):
            self._value = call()
            return
        fd, self._path = tempfile.mkstemp(prefix="hydroact-report-", suffix=".pickle")
        os.close(fd)

        def work() -> None:
            with open(self._path, "wb") as f:
                pickle.dump(call(), f, protocol=pickle.HIGHEST_PROTOCOL)

        self._pid = _fork(work)
        _PENDING.append(self)

    def _collect(self) -> bool:
        """Wait for the child; whether it wrote its value (read into ``_value``). Removes its file."""
        ok = False
        try:
            if self._pid > 0 and _reap(self._pid):
                with open(self._path, "rb") as f:
                    self._value = pickle.load(f)
                ok = True
        finally:
            self._pid = 0
            if self._path:
                os.unlink(self._path)
                self._path = ""
        return ok

    def result(self) -> Any:
        """The call's value: from the child, or computed in place if the child failed (its error raised here).

        Returns
        -------
        Any
        """
        if self._value is _NOTHING and not self._collect():
            self._value = self._call()
        return self._value


# computations started by compute() and not yet collected
_PENDING: list[Pending] = []


def compute(call: Callable[..., Any], *args: Any, **kwargs: Any) -> Pending:
    """Start ``call(*args, **kwargs)`` in a forked child; its value comes from :meth:`Pending.result`.

    Only for work without compiled parallel loops (a forked child must not use the parent's
    OpenMP thread pool; e.g. ``stability_map(..., parallel=False)``) whose value pickles;
    where ``fork`` is not available the call runs at once.

    Parameters
    ----------
    call : callable
        The function.
    *args : Any
        Its positional arguments.
    **kwargs : Any
        Its keyword arguments.

    Returns
    -------
    Pending
    """
    return Pending(lambda: call(*args, **kwargs))


def begin() -> None:
    """Start a report: wait for any drawing or computation left from one that stopped early, forget it."""
    for pid, _ in _JOBS.values():
        if pid > 0:  # 0: finished (waitpid(0) would wait for any child of the process)
            _reap(pid)
    _JOBS.clear()
    while _PENDING:
        _PENDING.pop()._collect()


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
    _JOBS[key] = (_fork(lambda: plot(*args, **kwargs)), lambda: plot(*args, **kwargs))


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
