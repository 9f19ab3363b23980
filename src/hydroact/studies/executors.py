"""Running the chunks of a sweep: in this process, or as tasks on a Dask cluster.

A chunk is a few hundred points. :func:`run_chunk` simulates every point of a chunk
with :func:`hydroact.simulate_batch` (one call per experiment, parallel over the
cores with numba threads) and reduces the results to a metrics table at once, so
no time series outlives its chunk.

Executors yield ``(chunk_id, table)`` as chunks finish (a :class:`ChunkFailure` instead of
the table if the chunk's task itself failed, e.g. its workers kept dying):

- :class:`LocalExecutor` runs the chunks one after another in this process, each
  parallel over all cores;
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
import math
import os
import threading
from typing import Any, Iterator, Sequence

import numpy as np
import pandas as pd

from ..config import Config
from .grid import apply_point

__all__ = ["ChunkTask", "ChunkFailure", "WorkerProblem", "run_chunk", "warm_up", "LocalExecutor", "DaskExecutor"]

#: Guards concurrent chunk runs in one process when numba's threading layer is not thread safe.
_LAUNCH_LOCK = threading.Lock()


class WorkerProblem(RuntimeError):
    """The cluster cannot run the sweep (no workers, hydroact missing or another version)."""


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
    from ..simulate import Rodas4, simulate_batch

    cfg: Config = task["cfg"]
    solver = Rodas4(rtol=task["rtol"])
    keys: tuple[str, ...] = task["keys"]
    n = len(indices)
    reasons: list[list[str]] = [[] for _ in range(n)]
    metrics: dict[str, list[float]] = {}
    points: list[tuple[Any, dict[str, Any]] | None] = []
    for r in range(n):
        try:
            points.append(apply_point(cfg, keys, values[r], task["integer_keys"]))
        except Exception as exc:  # a non-physical sampled value fails its point only
            points.append(None)
            reasons[r].append(f"parameters: {_message(exc)}")
    for name in task["experiments"]:
        groups: dict[str, list[int]] = {}
        for r, pt in enumerate(points):
            if pt is None:
                continue
            act, exps = pt
            # simulate_batch needs one experiment and one command table (initial position) per call
            groups.setdefault(repr((exps[name], act.piston.initial_position)), []).append(r)
        cols: dict[str, np.ndarray] = {}  # metric -> values, in the order the metrics come
        for rows in groups.values():
            acts = [points[r][0] for r in rows]  # type: ignore[index]
            exp = points[rows[0]][1][name]  # type: ignore[index]
            try:
                batch = simulate_batch(acts, exp, solver, seed=int(task["seed"]) + int(chunk_id))
                outcomes = list(zip(batch.results, batch.errors))
            except Exception:  # unexpected: run the points one by one so only the culprit fails
                outcomes = []
                for a in acts:
                    try:
                        b = simulate_batch([a], exp, solver)
                        outcomes.append((b.results[0], b.errors[0]))
                    except Exception as exc:
                        outcomes.append((None, _message(exc)))
            for r, (res, err) in zip(rows, outcomes):
                if res is None:
                    reasons[r].append(f"{name}: {' '.join(str(err or 'failed').split())}")
                    continue
                try:
                    m = res.metrics()
                except Exception as exc:
                    reasons[r].append(f"{name}: metrics: {_message(exc)}")
                    continue
                for k, v in m.items():
                    if k not in cols:
                        cols[k] = np.full(n, math.nan)
                    cols[k][r] = float(v)
            del outcomes
        for k, v in cols.items():
            metrics[f"{name}.{k}"] = v
    data: dict[str, Any] = {"point": indices.astype(np.int64)}
    for j, k in enumerate(keys):
        data[k] = values[:, j].astype(float)
    data["status"] = ["failed" if rs else "ok" for rs in reasons]
    data["reason"] = pd.array(["; ".join(rs) if rs else None for rs in reasons], dtype="string")
    data.update(metrics)
    df = pd.DataFrame(data)
    df["status"] = df["status"].astype("string")
    return df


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
        simulate_batch([Actuator()], Step(duration=2e-3, sample_time=1e-3))
    return __version__


Work = Sequence[tuple[int, np.ndarray, np.ndarray]]  # (chunk id, point indices, values)


class LocalExecutor:
    """Chunks one after another in this process, each parallel over all cores."""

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
        for cid, idx, vals in work:
            try:
                out: pd.DataFrame | ChunkFailure = run_chunk(task, cid, idx, vals)
            except (MemoryError, RecursionError) as exc:  # anything else fails single points, not chunks
                out = ChunkFailure(exc)
            yield cid, out


class DaskExecutor:
    """One task per chunk on a dask.distributed cluster (existing, or a local one).

    Parameters
    ----------
    address : str, optional
        Scheduler address of an existing cluster, e.g. ``tcp://10.0.0.5:8786``.
    n_workers : int, optional
        Start a LocalCluster of this many single-threaded worker processes on
        127.0.0.1 instead (numba limited to one thread per worker).
    retries : int
        Times a task is retried (e.g. after its worker died).
    """

    name = "dask"

    def __init__(self, address: str | None = None, n_workers: int | None = None, retries: int = 2,
                 connect_timeout: float = 10.0) -> None:
        if (address is None) == (n_workers is None):
            raise ValueError("give either address or n_workers")
        self.address = address
        self.n_workers = n_workers
        self.retries = retries
        self.connect_timeout = connect_timeout
        self.client: Any = None
        self.cluster: Any = None
        self.description = ""

    def __enter__(self) -> "DaskExecutor":
        import logging

        from distributed import Client, LocalCluster

        if self.address is not None:
            self.client = Client(self.address, timeout=f"{self.connect_timeout}s")
        else:
            self.cluster = LocalCluster(n_workers=self.n_workers, threads_per_worker=1, processes=True,
                                        host="127.0.0.1", dashboard_address=None, silence_logs=logging.ERROR,
                                        env={"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"})
            self.client = Client(self.cluster)
        info = self.client.scheduler_info()
        workers = info.get("workers", {})
        if not workers:
            with contextlib.suppress(Exception):
                self.client.wait_for_workers(1, timeout=self.connect_timeout)
            info = self.client.scheduler_info()
            workers = info.get("workers", {})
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
        threads = sum(int(w.get("nthreads", 1)) for w in workers.values())
        where = self.address or f"local cluster {self.client.scheduler.address}"
        n = len(workers)
        self.description = (f"dask, {where} ({n} worker{'s' if n != 1 else ''}, "
                            f"{threads} thread{'s' if threads != 1 else ''})")
        return self

    def __exit__(self, *exc: object) -> None:
        with contextlib.suppress(Exception):
            if self.client is not None:
                self.client.close()
        with contextlib.suppress(Exception):
            if self.cluster is not None:
                self.cluster.close()
        self.client = self.cluster = None

    def run(self, task: ChunkTask, work: Work) -> Iterator[tuple[int, "pd.DataFrame | ChunkFailure"]]:
        from distributed import as_completed

        client = self.client
        [task_future] = client.scatter([task], broadcast=True, hash=False)
        futures = []
        ids = {}
        for cid, idx, vals in work:
            fut = client.submit(run_chunk, task_future, cid, idx, vals, pure=False, retries=self.retries,
                                key=f"hydroact-chunk-{cid:05d}-{os.getpid()}-{id(work)}")
            ids[fut.key] = cid
            futures.append(fut)
        try:
            for fut in as_completed(futures):
                cid = ids[fut.key]
                try:
                    out: pd.DataFrame | ChunkFailure = fut.result()
                except Exception as exc:  # e.g. KilledWorker: retried, still failing; the others go on
                    out = ChunkFailure(exc)
                fut.release()
                yield cid, out
        finally:
            for fut in futures:
                with contextlib.suppress(Exception):
                    fut.cancel()
