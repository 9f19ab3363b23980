"""Parameter sweeps: grids and samples of configuration keys, run in chunks, stored as they finish.

A sweep runs every point (a set of parameter values applied to a base
configuration) through the chosen experiments and records all metrics, named
``EXPERIMENT.METRIC`` (``step.rise_time``, ``disturbance.max_disturbance_force``),
the point's parameter values (SI), a ``status`` ("ok" or "failed") and the
failure ``reason``. A failing point never stops the sweep.

Points are shuffled (seeded) into chunks so that expensive points spread out; each
chunk is simulated with :func:`hydroact.simulate_batch` and reduced to a metrics
table at once, written to ``DIR/parts/`` as soon as it is done. When all chunks
are done, ``DIR/results.parquet`` and ``DIR/results.csv`` hold every point, sorted
by point number. An interrupted sweep continues with ``resume=True``: only chunks
without a part file are computed, and the final table equals that of an
uninterrupted run exactly.

Example::

    from hydroact.studies import plan_sweep, run_sweep
    plan = plan_sweep("default", params=["accumulators.stiffness=log:1e4 N/m:1e8 N/m:50"])
    summary = run_sweep(plan, "out/stiffness")
    summary.table  # a pandas DataFrame
"""

from __future__ import annotations

import json
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pandas as pd

from ..config import Config
from ..solver.tolerances import STUDY_RTOL
from . import store
from .executors import ChunkFailure, DaskExecutor, LocalExecutor, WorkerProblem, make_task
from .grid import (
    MAX_POINTS,
    SAMPLING_METHODS,
    ParamSpec,
    SweepError,
    check_point_count,
    generate_points,
    parse_param,
    resolve_params,
)
from .options import DEFAULT_CHUNK_SIZE, EXPERIMENT_CHOICES  # shared with the CLI

__all__ = ["SweepPlan", "SweepSummary", "plan_sweep", "run_sweep", "sweep", "EXPERIMENT_CHOICES",
           "DEFAULT_CHUNK_SIZE", "stored_chunk_size"]

META_FORMAT = 1


@dataclass(frozen=True)
class SweepPlan:
    """Everything that defines a sweep's results: configuration, specs, points, experiments, chunks."""

    config: Config
    source: str
    overrides: tuple[str, ...]
    specs: tuple[ParamSpec, ...]
    points: np.ndarray
    experiments: tuple[str, ...]
    samples: int | None
    sampling: str
    seed: int
    chunk_size: int
    chunks: tuple[tuple[int, ...], ...]
    rtol: float = STUDY_RTOL  # the solver's relative tolerance

    @property
    def keys(self) -> tuple[str, ...]:
        return tuple(s.key for s in self.specs)

    @property
    def n_points(self) -> int:
        return int(self.points.shape[0])

    def meta(self) -> dict[str, Any]:
        """The content of ``meta.json``."""
        from .. import __version__

        return {
            "format": META_FORMAT,
            "hydroact_version": __version__,
            "source": self.source,
            "overrides": list(self.overrides),
            "config_toml": self.config.to_toml(),
            "params": [s.to_json() for s in self.specs],
            "samples": self.samples,
            "sampling": self.sampling,
            "seed": self.seed,
            "rtol": self.rtol,
            "experiments": list(self.experiments),
            "n_points": self.n_points,
            "point_columns": list(self.keys),
            "points": self.points.tolist(),
            "chunk_size": self.chunk_size,
            "chunks": [list(c) for c in self.chunks],
        }


@dataclass
class SweepSummary:
    """What a finished sweep did."""

    out: Path
    n_points: int
    n_ok: int
    n_failed: int
    n_computed: int
    wall_time: float
    executor: str
    table: pd.DataFrame = field(repr=False)
    startup_time: float = 0.0
    rejected_parts: tuple[int, ...] = ()

    @property
    def points_per_second(self) -> float:
        return self.n_computed / self.wall_time if self.wall_time > 0 else math.nan

    def text(self) -> str:
        start = f" (+ {self.startup_time:.1f} s start-up)" if self.startup_time >= 0.05 else ""
        resumed = "" if self.n_computed == self.n_points else f" ({self.n_computed} computed now, the rest resumed)"
        if self.rejected_parts:
            n = len(self.rejected_parts)
            resumed += (f"; {n} stored part{'s' if n > 1 else ''} failed {'their' if n > 1 else 'its'} checksum "
                        f"or points check and {'were' if n > 1 else 'was'} computed again")
        rate = (f"wall time {self.wall_time:.1f} s, {self.points_per_second:.1f} points/s on {self.executor}{start}"
                if self.n_computed else "nothing left to compute: every chunk was stored already")
        return (f"{self.n_points} points: {self.n_ok} ok, {self.n_failed} failed{resumed}\n"
                f"{rate}\n"
                f"results in {self.out}/ (results.parquet, results.csv, meta.json)")


def _experiments(which: str | Sequence[str]) -> tuple[str, ...]:
    if isinstance(which, str):
        if which not in EXPERIMENT_CHOICES:
            raise SweepError(f"--experiment must be one of {', '.join(EXPERIMENT_CHOICES)}, got {which!r}")
        return ("step", "disturbance") if which == "both" else (which,)
    out = tuple(which)
    bad = [e for e in out if e not in ("step", "disturbance", "square")]
    if bad or not out:
        raise SweepError(f"unknown experiment {bad[0] if bad else ''!r}; use step, disturbance (or square)")
    return out


def _chunks(n: int, chunk_size: int, seed: int) -> tuple[tuple[int, ...], ...]:
    """Points shuffled (seeded) into chunks of at most ``chunk_size``; each chunk sorted."""
    n_chunks = max(1, math.ceil(n / chunk_size))
    order = np.random.default_rng([seed, 0x5EED]).permutation(n)
    return tuple(tuple(int(i) for i in np.sort(c)) for c in np.array_split(order, n_chunks))


def plan_sweep(config: str | Path = "default", params: Sequence[str | ParamSpec] = (),
               overrides: Sequence[str] = (), experiments: str | Sequence[str] = "both",
               samples: int | None = None, sampling: str = "lhs", seed: int = 0,
               chunk_size: int = DEFAULT_CHUNK_SIZE, rtol: float | None = None,
               max_points: int = MAX_POINTS) -> SweepPlan:
    """Validate a sweep and generate its points and chunks.

    Parameters
    ----------
    config : str or Path
        A preset name or a TOML file.
    params : list of str
        ``KEY=SPEC`` strings (see :mod:`hydroact.studies.grid`).
    overrides : list of str
        ``KEY=VALUE`` changes of the base configuration (like ``--set``).
    experiments : "step", "disturbance", "both" or a list of names
    samples, sampling, seed
        Sampling of distributions (``lhs`` or ``random``); the seed also sets the
        shuffle of points into chunks.
    chunk_size : int
        Points per chunk.
    rtol : float, optional
        Relative tolerance of the solver; default ``hydroact.simulate.STUDY_RTOL``, the
        loosest at which every metric stays within 1e-3 of its converged value.
    max_points : int
        Refuse sweeps of more points (default :data:`~hydroact.studies.grid.MAX_POINTS`,
        one million), counted from the specs before any value is converted or validated.
        Every point is held in memory and in ``meta.json`` (a million points of two keys
        take about 0.8 GiB to plan and a 65 MB ``meta.json``); raise the limit on purpose.

    Raises
    ------
    SweepError, ConfigError
        Invalid specs, keys, values or options, or too many points (one-line messages).
    """
    if rtol is not None and not (isinstance(rtol, (int, float)) and 1e-13 <= rtol < 1.0):
        raise SweepError(f"--rtol must lie in [1e-13, 1), got {rtol!r}")
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, (int, np.integer)) or chunk_size < 1:
        raise SweepError(f"--chunk-size must be an integer >= 1, got {chunk_size!r}")
    if sampling not in SAMPLING_METHODS:
        raise SweepError(f"--sampling must be one of {', '.join(SAMPLING_METHODS)}, got {sampling!r}")
    if isinstance(max_points, bool) or not isinstance(max_points, (int, np.integer)) or max_points < 1:
        raise SweepError(f"--max-points must be an integer >= 1, got {max_points!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2**63:
        raise SweepError(f"--seed must be an integer from 0 to 2^63 - 1, got {seed!r}")
    exps = _experiments(experiments)
    source = str(config)
    parsed = [parse_param(p) if isinstance(p, str) else p for p in params]
    check_point_count(parsed, samples, int(max_points))  # before any value is built
    cfg, specs = resolve_params(source, list(overrides), parsed, max_points=int(max_points))
    for name in exps:  # the base configuration's commands within its stroke, for the experiments that run
        cfg.experiment(name)
    points = generate_points(specs, samples, sampling, seed, max_points=int(max_points))
    return SweepPlan(config=cfg, source=source, overrides=tuple(overrides), specs=tuple(specs), points=points,
                     experiments=exps, samples=samples, sampling=sampling, seed=int(seed),
                     chunk_size=int(chunk_size), chunks=_chunks(points.shape[0], int(chunk_size), int(seed)),
                     rtol=STUDY_RTOL if rtol is None else float(rtol))


# --------------------------------------------------------------------------- resume

_MATCH_FIELDS = ("format", "hydroact_version", "config_toml", "params", "samples", "sampling", "seed", "rtol",
                 "experiments", "n_points", "point_columns", "points", "chunk_size", "chunks")
_LABELS = {"config_toml": "resolved configuration", "params": "--param specs", "points": "points",
           "hydroact_version": "hydroact version", "chunk_size": "--chunk-size", "chunks": "chunks",
           "point_columns": "--param keys", "n_points": "number of points", "format": "meta.json format"}


def _check_resume(out: Path, plan: SweepPlan) -> None:
    try:
        old = store.read_meta(out)
    except FileNotFoundError:
        raise SweepError(f"{out}: no {store.META}; nothing to resume (remove the folder or choose "
                         f"another --out)") from None
    except (OSError, ValueError) as exc:
        raise SweepError(f"{out}/{store.META}: unreadable ({exc})") from None
    new = json.loads(json.dumps(plan.meta()))  # same float round trip as the stored file
    for k in _MATCH_FIELDS:
        if old.get(k) != new.get(k):
            what = _LABELS.get(k, f"--{k}")
            detail = ""
            if k in ("samples", "sampling", "seed", "rtol", "experiments", "chunk_size", "hydroact_version"):
                detail = f" (stored {old.get(k)!r}, requested {new.get(k)!r})"
            raise SweepError(f"--resume: {out} holds a different sweep: its {what} differs{detail}; "
                             f"run the same command as before, or choose another --out")


def stored_chunk_size(out: Path) -> int | None:
    try:
        v = store.read_meta(out).get("chunk_size")
    except (OSError, ValueError):
        return None
    return int(v) if isinstance(v, int) else None


# --------------------------------------------------------------------------- running

def _executor(scheduler: str | None, workers: int | None, worker_timeout: float) -> Any:
    if scheduler is not None and workers is not None:
        raise SweepError("give either --scheduler ADDRESS or --workers N, not both")
    if not (isinstance(worker_timeout, (int, float)) and worker_timeout > 0 and math.isfinite(worker_timeout)):
        raise SweepError(f"--worker-timeout must be a number of seconds > 0, got {worker_timeout!r}")
    if workers is not None:
        if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
            raise SweepError(f"--workers must be an integer >= 1, got {workers!r}")
        return DaskExecutor(n_workers=int(workers), worker_timeout=float(worker_timeout))
    if scheduler is not None:
        try:
            return DaskExecutor(address=scheduler, worker_timeout=float(worker_timeout))
        except WorkerProblem as exc:
            raise SweepError(str(exc)) from None
    return LocalExecutor()


def _progress(total: int, initial: int, quiet: bool) -> Any:
    from tqdm import tqdm

    disable = quiet or not sys.stderr.isatty()
    return tqdm(total=total, initial=initial, unit="pt", desc="sweep", file=sys.stderr, disable=disable,
                smoothing=0.1, dynamic_ncols=True)


def _check_folder(out: Path, plan: SweepPlan, resume: bool) -> None:
    """Check (under the lock) that ``out`` may take this sweep."""
    if store.is_blank(out):  # new, empty, or killed during start-up: begin afresh
        return
    if not resume:
        raise SweepError(f"--out {str(out)!r} exists and is not empty; add --resume to continue the sweep "
                         f"stored there, or choose another folder")
    _check_resume(out, plan)


def _prepare(out: Path, plan: SweepPlan) -> None:
    """Remove leftovers of interrupted writes; in a blank folder, write ``meta.json`` first."""
    blank = store.is_blank(out)
    store.clean_temporaries(out)
    if blank:
        store.write_meta(out, plan.meta())
    (out / store.PARTS).mkdir(parents=True, exist_ok=True)


def run_sweep(plan: SweepPlan, out: str | Path, resume: bool = False, scheduler: str | None = None,
              workers: int | None = None, quiet: bool = True, worker_timeout: float = 60.0) -> SweepSummary:
    """Run (or continue) a sweep into the folder ``out``.

    Parameters
    ----------
    plan : SweepPlan
        From :func:`plan_sweep`.
    out : path
        Output folder; must be missing or empty (or hold only an empty ``parts/``, as a
        sweep killed during start-up leaves it) unless ``resume``. Locked while the
        sweep runs: a second sweep into the same folder is refused.
    resume : bool
        Continue the sweep stored in ``out`` (it must be the same sweep). Part files
        whose checksum or points do not match are computed again.
    scheduler : str, optional
        Address of a Dask scheduler (``tcp://HOST:8786``) to run the chunks on.
    workers : int, optional
        Start a local Dask cluster with this many single-threaded workers.
    quiet : bool
        No progress bar (it is shown on a terminal only anyway).
    worker_timeout : float
        On Dask: seconds to wait for a worker when all are lost before stopping (the
        finished chunks are kept for ``resume``) [s].

    Returns
    -------
    SweepSummary
        Counts, timing and the final table (sorted by point).

    Raises
    ------
    SweepError
        Invalid options, a folder that is in use, not empty or holds another sweep,
        chunks that could not be computed, workers that did not come back, or a file
        that could not be written (the message names it).
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise SweepError(f"--out {str(out)!r} is a file, not a folder")
    executor = _executor(scheduler, workers, worker_timeout)
    blank = store.is_blank(out)
    if not blank and not resume:  # refused before anything (even the lock) is written there
        raise SweepError(f"--out {str(out)!r} exists and is not empty; add --resume to continue the sweep "
                         f"stored there, or choose another folder")
    if not blank and not (out / store.META).exists():
        raise SweepError(f"{out}: no {store.META}; nothing to resume (remove the folder or choose "
                         f"another --out)")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SweepError(f"cannot create --out {str(out)!r}: {exc.strerror or exc}") from None
    with store.lock(out):
        _check_folder(out, plan, resume)
        return _run_locked(plan, out, executor, quiet)


def _run_locked(plan: SweepPlan, out: Path, executor: Any, quiet: bool) -> SweepSummary:
    chunks = [list(c) for c in plan.chunks]
    task = make_task(plan.config, plan.keys, [s.key for s in plan.specs if s.integer], plan.experiments, plan.seed,
                     plan.rtol)
    computed = 0
    failures: list[tuple[int, str]] = []
    t_start = time.perf_counter()
    bar = None
    try:
        with executor:  # started before the folder is written: a cluster that fails leaves it blank
            _prepare(out, plan)
            done, rejected = store.completed_chunks(out, chunks)
            todo = [cid for cid in range(len(chunks)) if cid not in done]
            bar = _progress(plan.n_points, sum(len(chunks[c]) for c in done), quiet)
            work = [(cid, np.asarray(chunks[cid], dtype=np.int64), plan.points[chunks[cid]]) for cid in todo]
            t0 = time.perf_counter()  # after the cluster start-up and the check of stored parts
            for cid, df in executor.run(task, work):
                if isinstance(df, ChunkFailure):
                    failures.append((cid, df.message))
                    continue
                store.write_part(out, cid, df)
                computed += len(df)
                bar.update(len(df))
                del df
    except WorkerProblem as exc:
        hint = (f"; the finished chunks are stored in {out}/{store.PARTS}: run the same command with --resume "
                f"to continue" if exc.resumable else "")
        raise SweepError(f"{exc}{hint}") from None
    finally:
        if bar is not None:
            bar.close()
    if failures:
        cid, msg = failures[0]
        n_lost = sum(len(chunks[c]) for c, _ in failures)
        raise SweepError(f"{len(failures)} chunk(s) ({n_lost} points) could not be computed, first chunk {cid}: "
                         f"{msg}; the other chunks are stored in {out}/parts; run the same command with "
                         f"--resume to retry")
    wall = time.perf_counter() - t0
    startup = t0 - t_start
    table = store.assemble_results(out, len(chunks), plan.keys, plan.n_points, plan.experiments)
    n_ok = int((table["status"] == "ok").sum())
    return SweepSummary(out=out, n_points=plan.n_points, n_ok=n_ok, n_failed=plan.n_points - n_ok,
                        n_computed=computed, wall_time=wall, executor=executor.description, table=table,
                        startup_time=startup, rejected_parts=tuple(rejected))


def sweep(config: str | Path, params: Sequence[str | ParamSpec], out: str | Path, overrides: Sequence[str] = (),
          experiments: str | Sequence[str] = "both", samples: int | None = None, sampling: str = "lhs",
          seed: int = 0, chunk_size: int = DEFAULT_CHUNK_SIZE, resume: bool = False, scheduler: str | None = None,
          workers: int | None = None, quiet: bool = True, max_points: int = MAX_POINTS,
          worker_timeout: float = 60.0) -> SweepSummary:
    """Plan and run a sweep in one call: ``sweep("default", ["piston.mass=lin:0.1:1:10"], "out/mass")``.

    Parameters
    ----------
    config, params, overrides, experiments, samples, sampling, seed, chunk_size, max_points
        As for :func:`plan_sweep`.
    out, resume, scheduler, workers, quiet, worker_timeout
        As for :func:`run_sweep`.

    Returns
    -------
    SweepSummary
    """
    plan = plan_sweep(config, params, overrides=overrides, experiments=experiments, samples=samples,
                      sampling=sampling, seed=seed, chunk_size=chunk_size, max_points=max_points)
    return run_sweep(plan, out, resume=resume, scheduler=scheduler, workers=workers, quiet=quiet,
                     worker_timeout=worker_timeout)
