"""Running the chunks of a sweep: in this process, or as tasks on a Dask cluster.

A chunk is a few hundred points. :func:`run_chunk` simulates every point of a chunk
with :func:`hydroact.simulate_batch` (one batch per experiment, parallel over the
cores with numba threads, ``output="metrics"``: each run's metrics are computed in
compiled code right after its integration), so no time series outlives its run.
A chunk goes through three stages: prepared (points built and assembled: Python),
computed (integration and metrics: compiled, without the GIL) and finished (its table).

Executors yield ``(chunk_id, table)`` as chunks finish (a :class:`ChunkFailure` instead of
the table if the chunk's task itself failed, e.g. its workers kept dying):

- :class:`LocalExecutor` runs the chunks one after another in this process, each
  parallel over all cores, the compiled stage of one chunk in a worker thread while
  this thread prepares the next chunk and finishes the previous one;
- :class:`DaskExecutor` submits one task per chunk to a ``dask.distributed``
  cluster: an existing one (``address``) or a :class:`~distributed.LocalCluster`
  of ``n_workers`` single-threaded worker processes on the loopback interface.
  Tasks are retried on other workers if a worker is lost.

Inside a Dask worker, each task uses ``cores // worker threads`` numba threads
(at least 1), so a worker with one thread per core does not oversubscribe the
machine; the environment variable ``NUMBA_NUM_THREADS`` of the worker caps it.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import logging
import math
import os
import pickle
import threading
import time
from typing import Any, Iterator, Sequence

import numpy as np
import pandas as pd

from ..config import Config
from .grid import apply_point

__all__ = ["ChunkTask", "ChunkFailure", "WorkerProblem", "run_chunk", "warm_up", "LocalExecutor", "DaskExecutor"]

#: Guards concurrent chunk runs in one process when numba's threading layer is not thread safe.
_LAUNCH_LOCK = threading.Lock()


class WorkerProblem(RuntimeError):
    """The cluster cannot run the sweep (no workers, hydroact missing or another version, workers lost).

    ``resumable`` is True when chunks may have been stored before the problem (continue with resume).
    """

    def __init__(self, message: str, resumable: bool = False) -> None:
        super().__init__(message)
        self.resumable = resumable


class ChunkFailure:
    """A chunk whose task raised (e.g. its workers kept dying); its points are not stored."""

    def __init__(self, exc: BaseException) -> None:
        self.message = _message(exc)


class ChunkTask(dict):  # a plain mapping: pickles small and stable
    """What a worker needs besides the points: the base configuration, keys, experiments."""


def make_task(cfg: Config, keys: Sequence[str], integer_keys: Sequence[str], experiments: Sequence[str],
              seed: int, rtol: float | None = None) -> ChunkTask:
    from ..solver.tolerances import STUDY_RTOL

    return ChunkTask(cfg=cfg, keys=tuple(keys), integer_keys=tuple(integer_keys),
                     experiments=tuple(experiments), seed=int(seed), rtol=STUDY_RTOL if rtol is None else float(rtol))


def _launch_guard() -> contextlib.AbstractContextManager[Any]:
    import numba

    try:
        layer = numba.threading_layer()
    except ValueError:  # not initialised yet: be careful for the first launch
        layer = None
    return _LAUNCH_LOCK if layer in (None, "workqueue") else contextlib.nullcontext()


def _numba_threads_for_task() -> int | None:
    """Numba threads for a task in a Dask worker (None outside Dask: keep the default)."""
    try:
        from distributed import get_worker

        worker = get_worker()
    except (ImportError, ValueError):
        return None
    import numba

    nthreads = getattr(worker, "nthreads", None) or getattr(getattr(worker, "state", None), "nthreads", 1) or 1
    return max(1, numba.config.NUMBA_NUM_THREADS // int(nthreads))


def _message(exc: BaseException) -> str:
    return " ".join(f"{type(exc).__name__}: {exc}".split())


def run_chunk(task: ChunkTask, chunk_id: int, indices: np.ndarray, values: np.ndarray) -> pd.DataFrame:
    """Simulate the points of one chunk and return their metrics table.

    Parameters
    ----------
    task : ChunkTask
        Base configuration, swept keys and experiments.
    chunk_id : int
        Number of the chunk (seeds the in-batch shuffle).
    indices : array of int
        Point numbers.
    values : array, shape (len(indices), len(keys))
        SI values of the swept keys at each point.

    Returns
    -------
    DataFrame
        One row per point: ``point``, the keys, ``status`` ("ok"/"failed"),
        ``reason`` (None if ok) and ``EXPERIMENT.METRIC`` columns (NaN if that
        experiment failed). A failing point never raises.
    """
    threads = _numba_threads_for_task()
    if threads is not None:
        import numba

        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    with _launch_guard():
        return _run_chunk(task, chunk_id, np.asarray(indices, dtype=np.int64), np.asarray(values, dtype=float))


def _run_chunk(task: ChunkTask, chunk_id: int, indices: np.ndarray, values: np.ndarray) -> pd.DataFrame:
    work = _prepare_chunk(task, chunk_id, indices, values)
    _compute_chunk(work)
    return _finish_chunk(work)


@dataclasses.dataclass
class _Group:
    """The points of a chunk that run in one batch: one experiment, one command table."""

    name: str
    rows: list[int]
    acts: list[Any]
    exp: Any
    prep: Any = None  # the assembled batch (simulate._Prepared); None: assembling it raised
    batch: Any = None  # its BatchResult once computed; None: run the points one by one


@dataclasses.dataclass
class _ChunkWork:
    """A chunk between its three stages: prepared (Python), computed (compiled), finished (its table)."""

    task: ChunkTask
    chunk_id: int
    indices: np.ndarray
    values: np.ndarray
    reasons: list[list[str]]
    groups: list[_Group]


def _prepare_chunk(task: ChunkTask, chunk_id: int, indices: np.ndarray, values: np.ndarray) -> _ChunkWork:
    """Build the chunk's points and assemble their batches: the Python part of a chunk."""
    from ..simulate import Rodas4, _prepare_batch

    cfg: Config = task["cfg"]
    solver = Rodas4(rtol=task["rtol"])
    keys: tuple[str, ...] = task["keys"]
    n = len(indices)
    reasons: list[list[str]] = [[] for _ in range(n)]
    points: list[tuple[Any, dict[str, Any]] | None] = []
    for r in range(n):
        try:
            points.append(apply_point(cfg, keys, values[r], task["integer_keys"], task["experiments"]))
        except Exception as exc:  # a non-physical sampled value fails its point only
            points.append(None)
            reasons[r].append(f"parameters: {_message(exc)}")
    groups: list[_Group] = []
    for name in task["experiments"]:
        by_key: dict[tuple[str, str], list[int]] = {}
        shown: dict[int, str] = {}  # repr of each experiment object (the points share them unless swept)
        for r, pt in enumerate(points):
            if pt is None:
                continue
            act, exps = pt
            exp = exps[name]
            text = shown.get(id(exp))
            if text is None:
                text = shown[id(exp)] = repr(exp)
            # simulate_batch needs one experiment and one command table (initial position) per call
            by_key.setdefault((text, repr(act.start_position)), []).append(r)
        for rows in by_key.values():
            g = _Group(name, rows, [points[r][0] for r in rows], points[rows[0]][1][name])  # type: ignore[index]
            try:
                g.prep = _prepare_batch(g.acts, g.exp, solver)
            except Exception:  # unexpected: the points run one by one, so only the culprit fails
                g.prep = None
            groups.append(g)
    return _ChunkWork(task, chunk_id, indices, values, reasons, groups)


def _compute_chunk(work: _ChunkWork) -> None:
    """The compiled part of a chunk: integration and metrics of every batch (releases the GIL)."""
    from ..simulate import _run_prepared

    for g in work.groups:
        if g.prep is None:
            continue
        try:
            g.batch = _run_prepared(g.prep, int(work.task["seed"]) + int(work.chunk_id), "metrics")
        except Exception:  # unexpected: the points run one by one, so only the culprit fails
            g.batch = None
        g.prep = None


def _finish_chunk(work: _ChunkWork) -> pd.DataFrame:
    """The chunk's table from its computed batches (points of a batch that raised run one by one here)."""
    from ..simulate import Rodas4

    task, n, reasons = work.task, len(work.indices), work.reasons
    metrics: dict[str, np.ndarray] = {}
    for name in task["experiments"]:
        cols: dict[str, np.ndarray] = {}  # metric -> values, in the order the metrics come
        for g in (g for g in work.groups if g.name == name):
            if g.batch is not None:
                errors, per_run = g.batch.errors, g.batch.metrics
            else:
                with _launch_guard():
                    errors, per_run = _one_by_one(g.acts, g.exp, Rodas4(rtol=task["rtol"]))
            good = [j for j, err in enumerate(errors) if err is None]
            for r, err in zip(g.rows, errors):
                if err is not None:
                    reasons[r].append(f"{name}: {' '.join(str(err).split())}")
            if good:  # an experiment's columns appear with its first successful run
                idx = np.asarray(g.rows, dtype=np.int64)[good]
                for k, v in per_run.items():
                    cols.setdefault(k, np.full(n, math.nan))[idx] = v[good]
        for k, v in cols.items():
            metrics[f"{name}.{k}"] = v
    data: dict[str, Any] = {"point": work.indices.astype(np.int64)}
    for j, k in enumerate(task["keys"]):
        data[k] = work.values[:, j].astype(float)
    data["status"] = ["failed" if rs else "ok" for rs in reasons]
    data["reason"] = pd.array(["; ".join(rs) if rs else None for rs in reasons], dtype="string")
    data.update(metrics)
    df = pd.DataFrame(data)
    df["status"] = df["status"].astype("string")
    return df


def _one_by_one(acts: list[Any], exp: Any, solver: Any) -> tuple[list[str | None], dict[str, np.ndarray]]:
    """Errors and metrics of runs simulated one at a time (after a batch raised unexpectedly)."""
    from ..simulate import simulate_batch

    errors: list[str | None] = []
    per_run: dict[str, np.ndarray] = {}
    for j, a in enumerate(acts):
        try:
            b = simulate_batch([a], exp, solver, output="metrics")
            errors.append(b.errors[0])
            for k, v in (b.metrics or {}).items():
                per_run.setdefault(k, np.full(len(acts), math.nan))[j] = v[0]
        except Exception as exc:
            errors.append(_message(exc))
    return errors, per_run


# --------------------------------------------------------------------------- executors

def warm_up() -> str:
    """Load (or compile) the solver in this process with a tiny run, so chunk timings are fair.

    Returns the hydroact version of this process.
    """
    from .. import __version__
    from ..actuator import Actuator
    from ..experiments import Step
    from ..simulate import simulate_batch

    threads = _numba_threads_for_task()
    if threads is not None:
        import numba

        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    with _launch_guard():
        simulate_batch([Actuator()], Step(duration=2e-3, sample_time=1e-3), output="metrics")
    return __version__


Work = Sequence[tuple[int, np.ndarray, np.ndarray]]  # (chunk id, point indices, values)


class LocalExecutor:
    """Chunks one after another in this process, each parallel over all cores.

    Pipelined: while a worker thread runs the compiled integration and metrics of one
    chunk (which release the GIL), this thread builds and assembles the next chunk's
    points, and the finished chunk's table is made and stored. Tables come in chunk order.
    """

    name = "local"

    def __init__(self) -> None:
        cores = os.cpu_count() or 1
        self.description = f"local ({cores} core{'s' if cores != 1 else ''})"

    def __enter__(self) -> "LocalExecutor":
        warm_up()
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def run(self, task: ChunkTask, work: Work) -> Iterator[tuple[int, "pd.DataFrame | ChunkFailure"]]:
        from concurrent.futures import Future, ThreadPoolExecutor

        items = list(work)
        pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="hydroact-chunk")

        def compute(cw: _ChunkWork) -> None:
            with _launch_guard():
                _compute_chunk(cw)

        def start(i: int) -> tuple[int, "_ChunkWork | ChunkFailure", Future[None] | None]:
            cid, idx, vals = items[i]
            try:
                cw = _prepare_chunk(task, cid, np.asarray(idx, dtype=np.int64), np.asarray(vals, dtype=float))
            except (MemoryError, RecursionError) as exc:  # anything else fails single points, not chunks
                return cid, ChunkFailure(exc), None
            return cid, cw, pool.submit(compute, cw)  # queued behind the chunk being computed

        try:
            nxt = start(0) if items else None
            for i in range(len(items)):
                assert nxt is not None
                cid, cw, fut = nxt
                nxt = start(i + 1) if i + 1 < len(items) else None  # while chunk i computes
                out: pd.DataFrame | ChunkFailure = cw if isinstance(cw, ChunkFailure) else ChunkFailure(
                    RuntimeError("not computed"))
                if fut is not None and isinstance(cw, _ChunkWork):
                    try:
                        fut.result()
                        out = _finish_chunk(cw)  # while chunk i + 1 computes
                    except (MemoryError, RecursionError) as exc:
                        out = ChunkFailure(exc)
                yield cid, out
        finally:
            pool.shutdown(wait=True, cancel_futures=True)


#: Seconds between checks of the cluster while no chunk finishes.
_POLL = 0.5


def _run_remote(payload: bytes, chunk_id: int, indices: np.ndarray, values: np.ndarray) -> pd.DataFrame:
    """A Dask task: the chunk's task travels with it (pickled once by the client), nothing is scattered."""
    return run_chunk(_task_from(payload), chunk_id, indices, values)


@functools.lru_cache(maxsize=4)
def _task_from(payload: bytes) -> ChunkTask:
    task: ChunkTask = pickle.loads(payload)
    return task


@contextlib.contextmanager
def _quiet_dask_logs() -> Iterator[None]:
    """Keep Dask's own log lines (worker deaths, reconnections) off stderr: the sweep reports what matters."""
    names = ["distributed"] + [n for n in logging.root.manager.loggerDict if n.startswith("distributed.")]
    loggers = [logging.getLogger(n) for n in names]
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        for lg, lvl in zip(loggers, levels):
            lg.setLevel(lvl)


def _bad_address(address: str, exc: BaseException) -> WorkerProblem:
    return WorkerProblem(f"cannot use the Dask scheduler {address!r}: {_message(exc)} (give its address as "
                         f"tcp://HOST:PORT, as 'dask scheduler' prints it)")


def _check_address(address: str) -> None:
    """Raise :class:`WorkerProblem` for an address Dask cannot parse (before connecting)."""
    from distributed.comm import parse_address
    from distributed.comm.addressing import parse_host_port

    try:
        _, location = parse_address(str(address))
        parse_host_port(location)
    except (ValueError, TypeError) as exc:
        raise _bad_address(address, exc) from None


class DaskExecutor:
    """One task per chunk on a dask.distributed cluster (existing, or a local one).

    Each task carries the chunk's points and the (pickled) base configuration, so no
    task depends on data held by a worker: when workers are lost, their tasks run
    again on the workers that remain or come back (a local cluster restarts its
    workers itself). If no worker is left for ``worker_timeout`` seconds, :meth:`run`
    raises :class:`WorkerProblem`; the chunks finished until then are kept.

    Parameters
    ----------
    address : str, optional
        Scheduler address of an existing cluster, e.g. ``tcp://10.0.0.5:8786``.
    n_workers : int, optional
        Start a LocalCluster of this many single-threaded worker processes on
        127.0.0.1 instead (numba limited to one thread per worker).
    retries : int
        Times a task that raised is retried.
    connect_timeout : float
        Seconds to wait for the scheduler and its first worker [s].
    worker_timeout : float
        Seconds to wait for a worker to (re)appear while there is none [s].
    """

    name = "dask"

    def __init__(self, address: str | None = None, n_workers: int | None = None, retries: int = 2,
                 connect_timeout: float = 10.0, worker_timeout: float = 60.0) -> None:
        if (address is None) == (n_workers is None):
            raise ValueError("give either address or n_workers")
        self.address = address
        self.n_workers = n_workers
        self.retries = retries
        self.connect_timeout = connect_timeout
        self.worker_timeout = worker_timeout
        self.client: Any = None
        self.cluster: Any = None
        self.description = ""
        self._quiet: contextlib.ExitStack | None = None
        if address is not None:
            _check_address(address)

    def __enter__(self) -> "DaskExecutor":
        self._quiet = contextlib.ExitStack()
        self._quiet.enter_context(_quiet_dask_logs())
        try:
            self._start()
        except BaseException:
            self.__exit__()
            raise
        return self

    def _connect(self) -> None:
        from distributed import Client, LocalCluster

        if self.address is None:
            self.cluster = LocalCluster(n_workers=self.n_workers, threads_per_worker=1, processes=True,
                                        host="127.0.0.1", dashboard_address=":0",
                                        silence_logs=logging.CRITICAL + 1,
                                        env={"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"})
            self.client = Client(self.cluster)
            return
        try:
            self.client = Client(self.address, timeout=f"{self.connect_timeout}s")
        except (ValueError, TypeError, OSError) as exc:
            raise _bad_address(self.address, exc) from None

    def _start(self) -> None:
        self._connect()
        workers = self.client.nthreads()
        if not workers:
            with contextlib.suppress(Exception):
                self.client.wait_for_workers(1, timeout=self.connect_timeout)
            workers = self.client.nthreads()
        if not workers:
            raise WorkerProblem(f"the Dask scheduler {self.address} has no workers (start some with "
                                f"'dask worker {self.address}')")
        from .. import __version__

        try:  # every worker loads the compiled solver before the clock starts
            versions = self.client.run(warm_up)
        except Exception as exc:
            raise WorkerProblem(f"the Dask workers cannot run hydroact: {type(exc).__name__}: {exc} "
                                f"(install hydroact {__version__} on every worker)") from None
        other = sorted({v for v in versions.values() if v != __version__})
        if other:
            raise WorkerProblem(f"the Dask workers run hydroact {', '.join(other)}, this is {__version__}; "
                                f"install the same version everywhere")
        threads = sum(int(n) for n in workers.values())
        where = self.address or f"local cluster {self.client.scheduler.address}"
        n = len(workers)
        self.description = (f"dask, {where} ({n} worker{'s' if n != 1 else ''}, "
                            f"{threads} thread{'s' if threads != 1 else ''})")

    def __exit__(self, *exc: object) -> None:
        with contextlib.suppress(Exception):
            if self.client is not None:
                self.client.close()
        with contextlib.suppress(Exception):
            if self.cluster is not None:
                self.cluster.close()
        self.client = self.cluster = None
        if self._quiet is not None:
            self._quiet.close()
            self._quiet = None

    def _n_workers(self) -> int:
        try:
            return len(self.client.nthreads())
        except Exception as exc:
            raise WorkerProblem(f"lost the Dask scheduler: {_message(exc)}", resumable=True) from None

    def run(self, task: ChunkTask, work: Work) -> Iterator[tuple[int, "pd.DataFrame | ChunkFailure"]]:
        from distributed import as_completed

        client = self.client
        payload = pickle.dumps(task, protocol=pickle.HIGHEST_PROTOCOL)
        ids = {}
        for cid, idx, vals in work:
            fut = client.submit(_run_remote, payload, cid, idx, vals, pure=False, retries=self.retries,
                                key=f"hydroact-chunk-{cid:05d}-{os.getpid()}-{id(work)}")
            ids[fut] = cid
        pending = set(ids)
        finished = as_completed(list(ids))
        checked = time.monotonic()
        alone_since: float | None = None  # since when no worker is left
        try:
            while pending:
                ready = finished.next_batch(block=False)
                if not ready:
                    time.sleep(0.01)
                    if time.monotonic() - checked < _POLL:
                        continue
                    checked = time.monotonic()
                    if self._n_workers():
                        alone_since = None
                    elif alone_since is None:
                        alone_since = checked
                    elif checked - alone_since > self.worker_timeout:
                        raise WorkerProblem(f"all Dask workers were lost and none came back within "
                                            f"{self.worker_timeout:g} s ({len(pending)} chunk(s) not computed)",
                                            resumable=True)
                    continue
                alone_since = None
                for fut in sorted(ready, key=lambda f: ids[f]):
                    pending.discard(fut)
                    try:
                        out: pd.DataFrame | ChunkFailure = fut.result()
                    except Exception as exc:  # e.g. KilledWorker: its point kills every worker; others go on
                        out = ChunkFailure(exc)
                    fut.release()
                    yield ids[fut], out
        finally:
            finished.clear()
            for fut in pending:
                with contextlib.suppress(Exception):
                    fut.cancel()
