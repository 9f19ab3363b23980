"""The sweep engine: specs, points, results against direct simulations, Dask, resume, errors."""

from __future__ import annotations

import contextlib
import json
import math
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import hydroact
from hydroact.cli import main
from hydroact.config import read_config
from hydroact.simulate import STUDY_RTOL
from hydroact.studies import SweepError, generate_points, parse_param, plan_sweep, resolve_params, run_sweep

#: Short experiments keep the sweeps fast.
SHORT = ("experiment.step.duration=50 ms", "experiment.disturbance.duration=80 ms")
STIFF = "accumulators.stiffness=log:1e4 N/m:1e8 N/m:{n}"

STUDY_SOLVER = hydroact.Rodas4(rtol=STUDY_RTOL)  # what sweeps run at by default


def _values(spec: str, source: str = "default") -> np.ndarray:
    _, [s] = resolve_params(source, [], [spec])
    return np.array(s.values)


# --------------------------------------------------------------------------- specs

def test_lin_log_list_specs_with_units() -> None:
    np.testing.assert_allclose(_values("piston.mass=lin:0.1:1.5:8"), np.linspace(0.1, 1.5, 8), rtol=1e-14)
    np.testing.assert_allclose(_values("accumulators.stiffness=log:1e4:1e8:50"), np.logspace(4, 8, 50), rtol=1e-12)
    np.testing.assert_allclose(_values("accumulators.stiffness=log:1e4 N/m:1e8 N/m:50"), np.logspace(4, 8, 50),
                               rtol=1e-12)
    np.testing.assert_allclose(_values("accumulators.stiffness=log:10 kN/m:100 kN/m:3"), np.logspace(4, 5, 3),
                               rtol=1e-12)
    np.testing.assert_allclose(_values("experiment.step.amplitude=lin:1 mm:5 mm:3"), [1e-3, 3e-3, 5e-3], rtol=1e-14)
    np.testing.assert_array_equal(_values("accumulator_1.stiffness=[1e4, 3e4, 1e5]"), [1e4, 3e4, 1e5])
    np.testing.assert_array_equal(_values("accumulator_1.stiffness=1e4,3e4,1e5"), [1e4, 3e4, 1e5])
    np.testing.assert_allclose(_values("supply.supply_pressure_1=[21 MPa, 3000 psi, 2e7]"),
                               [21e6, 3000 * 6894.757293168361, 2e7], rtol=1e-12)
    np.testing.assert_array_equal(_values("piston.mass=lin:2:2:1"), [2.0])
    assert parse_param("piston.mass=0.5").items == ("0.5",)


def test_full_grid_order_first_parameter_slowest() -> None:
    _, specs = resolve_params("default", [], ["piston.mass=[1, 2]", "accumulator_1.stiffness=lin:1e4:3e4:3"])
    pts = generate_points(specs)
    expected = [[m, k] for m in (1.0, 2.0) for k in np.linspace(1e4, 3e4, 3)]
    np.testing.assert_array_equal(pts, expected)


def test_distributions_lhs_and_random() -> None:
    _, specs = resolve_params("default", [], ["load.mass=uniform:0.5 kg:1.5 kg", "piston.mass=normal:0.3:0.01"])
    n = 200
    lhs = generate_points(specs, samples=n, sampling="lhs", seed=3)
    assert lhs.shape == (n, 2)
    # Latin hypercube: exactly one sample in each of the n equal strata of the uniform
    strata = np.floor((lhs[:, 0] - 0.5) / 1.0 * n).astype(int)
    assert sorted(strata) == list(range(n))
    # the normal one maps strata of probability 1/n through the inverse CDF
    from scipy.stats import norm

    p = norm.cdf(lhs[:, 1], loc=0.3, scale=0.01)
    assert sorted(np.floor(p * n).astype(int)) == list(range(n))
    np.testing.assert_array_equal(lhs, generate_points(specs, samples=n, sampling="lhs", seed=3))
    assert not np.array_equal(lhs, generate_points(specs, samples=n, sampling="lhs", seed=4))
    rnd = generate_points(specs, samples=2000, sampling="random", seed=1)
    assert rnd[:, 0].min() >= 0.5 and rnd[:, 0].max() <= 1.5
    assert abs(rnd[:, 1].mean() - 0.3) < 5 * 0.01 / math.sqrt(2000)
    assert abs(rnd[:, 1].std() - 0.01) < 0.001
    # a grid combined with samples: each grid value meets every sample
    _, mixed = resolve_params("default", [], ["piston.mass=[1, 2]", "load.mass=uniform:1:2"])
    pts = generate_points(mixed, samples=5, seed=0)
    assert pts.shape == (10, 2)
    np.testing.assert_array_equal(pts[:5, 1], pts[5:, 1])
    np.testing.assert_array_equal(pts[:, 0], [1.0] * 5 + [2.0] * 5)


@pytest.mark.parametrize("spec, message", [
    ("accumulators.stiffnes=log:1e4:1e8:5", "did you mean 'stiffness'"),
    ("piston.mas=lin:1:2:3", "did you mean 'mass'"),
    ("pistn.mass=lin:1:2:3", "did you mean 'piston'"),
    ("accumulators.stiffness=log:1e4 Pa:1e8 Pa:5", "wrong dimension"),
    ("accumulators.stiffness=log:1e4 N/m:1e8 Pa:5", "wrong dimension"),
    ("accumulators.stiffness=log:1e4:1e8:0", "N must be >= 1"),
    ("accumulators.stiffness=log:1e4:1e8:2.5", "whole number"),
    ("accumulators.stiffness=log:0:1e8:5", "> 0"),
    ("accumulators.stiffness=lgo:1e4:1e8:5", "did you mean 'log'"),
    ("accumulators.stiffness=log:1e4:1e8", "log:START:STOP:N"),
    ("accumulators.stiffness=[1e4, -1]", "must be > 0"),
    ("accumulators.stiffness=[1e4, ]", "empty value"),
    ("accumulators.stiffness=uniform:2:1", "HI > LO"),
    ("accumulators.stiffness=normal:1e5:0", "SD > 0"),
    ("accumulators.stiffness", "KEY=SPEC"),
    ("name=[a, b]", "not a number"),
])
def test_bad_specs(spec: str, message: str) -> None:
    with pytest.raises((SweepError, hydroact.ConfigError)) as info:
        plan_sweep("default", [spec])
    text = str(info.value)
    assert message in text
    assert "\n" not in text


def test_sampling_options_are_checked() -> None:
    with pytest.raises(SweepError, match="needs --samples"):
        plan_sweep("default", ["load.mass=uniform:1:2"])
    with pytest.raises(SweepError, match="applies to distributions"):
        plan_sweep("default", ["load.mass=[1, 2]"], samples=3)
    with pytest.raises(SweepError, match="already swept"):
        plan_sweep("default", ["accumulators.stiffness=[1e5]", "accumulator_1.stiffness=[1e5]"])


# --------------------------------------------------------------------------- results

def _plan(tmp: Path | None = None, n: int = 6, **kw):  # type: ignore[no-untyped-def]
    return plan_sweep("default", [STIFF.format(n=n)], overrides=list(SHORT), **kw)


def test_sweep_equals_a_loop_of_simulate(tmp_path: Path) -> None:
    plan = plan_sweep("default", ["accumulators.stiffness=log:1e4:1e8:4", "piston.mass=[0.3, 0.6]"],
                      overrides=list(SHORT), chunk_size=3)
    summary = run_sweep(plan, tmp_path / "out")
    df = summary.table
    assert list(df["point"]) == list(range(8))
    assert (df["status"] == "ok").all() and summary.n_ok == 8
    cfg = read_config("default", list(SHORT))
    for _, row in df.iterrows():
        act = cfg.actuator.with_values(**{"accumulators.stiffness": row["accumulators.stiffness"],
                                          "piston.mass": row["piston.mass"]})
        for exp in ("step", "disturbance"):
            ref = hydroact.simulate(act, cfg.experiments[exp], STUDY_SOLVER).metrics()
            for k, v in ref.items():
                got = row[f"{exp}.{k}"]
                if math.isnan(v):
                    assert math.isnan(got), (exp, k)
                else:
                    assert got == pytest.approx(v, rel=1e-12, abs=1e-300), (exp, k)
    # the stored tables are the returned one
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "out" / "results.parquet"), df, check_exact=True)
    csv = pd.read_csv(tmp_path / "out" / "results.csv")
    np.testing.assert_array_equal(csv["step.rise_time"].to_numpy(), df["step.rise_time"].to_numpy())
    meta = json.loads((tmp_path / "out" / "meta.json").read_text())
    assert meta["hydroact_version"] == hydroact.__version__
    assert meta["points"] == plan.points.tolist()
    assert meta["config_toml"] == cfg.to_toml()
    assert sorted(i for c in meta["chunks"] for i in c) == list(range(8))
    assert len(list((tmp_path / "out" / "parts").glob("chunk-*.parquet"))) == 3


def test_failing_point_is_recorded_and_the_sweep_completes(tmp_path: Path) -> None:
    plan = plan_sweep("default", ["piston.external_force=[0, 1e7, 10 N]"], overrides=list(SHORT))
    summary = run_sweep(plan, tmp_path / "out")
    df = summary.table
    assert list(df["status"]) == ["ok", "failed", "ok"]
    assert summary.n_failed == 1
    reason = df.loc[1, "reason"]
    assert reason.startswith("step: ") and "steady" in reason and "disturbance: " in reason
    assert math.isnan(df.loc[1, "step.rise_time"]) and not math.isnan(df.loc[0, "step.rise_time"])
    assert pd.isna(df.loc[0, "reason"])


# --------------------------------------------------------------------------- faults: a deterministic hook

#: Imported by sweep processes and Dask workers under test: every chunk writes a marker
#: ``start-CHUNK-PID`` when it starts and then waits while the file ``hold`` exists (after the
#: first HYDROACT_TEST_HOLD_AFTER chunks of its process), so a test kills a process at a known
#: point: while it holds a chunk it has not finished.
HOOK = '''
import os, pathlib, time
from hydroact.studies import executors

_dir = pathlib.Path(os.environ["HYDROACT_TEST_MARKERS"])
_after = int(os.environ.get("HYDROACT_TEST_HOLD_AFTER", "0"))
# the compiled stage of a chunk, which both executors run (the local one in its worker thread)
_real = getattr(executors._compute_chunk, "real", executors._compute_chunk)  # once, even if imported twice
_started = [0]


def _compute_chunk(work):
    (_dir / f"start-{work.chunk_id:05d}-{os.getpid()}").touch()
    _started[0] += 1
    while _started[0] > _after and (_dir / "hold").exists():
        time.sleep(0.005)
    return _real(work)


_compute_chunk.real = _real
executors._compute_chunk = _compute_chunk
'''


@contextlib.contextmanager
def _hook(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, hold_after: int = 0):  # type: ignore[no-untyped-def]
    """The marker folder (held: chunks wait) and the hook module's path, also for subprocesses."""
    markers = tmp_path / "markers"
    markers.mkdir()
    (markers / "hold").touch()
    hook = tmp_path / "hydroact_test_hook.py"
    hook.write_text(HOOK)
    monkeypatch.setenv("HYDROACT_TEST_MARKERS", str(markers))
    monkeypatch.setenv("HYDROACT_TEST_HOLD_AFTER", str(hold_after))
    yield markers, hook


def _started(markers: Path) -> list[tuple[int, int]]:
    """(chunk, pid) of every chunk start so far, in the order the markers were written."""
    found = sorted(markers.glob("start-*"), key=lambda p: p.stat().st_mtime_ns)
    return [(int(p.name.split("-")[1]), int(p.name.split("-")[2])) for p in found]


def _wait_until(cond, what: str, timeout: float = 600.0) -> None:  # type: ignore[no-untyped-def]
    # waits for a state the processes reach and then hold (blocked in the hook): no race on timing
    deadline = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.01)


def _parts(out: Path) -> set[int]:
    return {int(p.stem.split("-")[1]) for p in (out / "parts").glob("chunk-*.parquet")}


class _Background:
    """``run_sweep`` in a thread; ``result()`` returns its summary or raises its exception."""

    def __init__(self, *args: object, **kw: object) -> None:
        self.box: dict[str, object] = {}
        self.thread = threading.Thread(target=self._go, args=args, kwargs=kw)
        self.thread.start()

    def _go(self, *args: object, **kw: object) -> None:
        try:
            self.box["summary"] = run_sweep(*args, **kw)  # type: ignore[arg-type]
        except BaseException as exc:  # noqa: BLE001 - handed to the main thread
            self.box["error"] = exc

    def result(self, timeout: float = 300.0):  # type: ignore[no-untyped-def]
        self.thread.join(timeout)
        assert not self.thread.is_alive(), "the sweep did not finish"
        if "error" in self.box:
            raise self.box["error"]  # type: ignore[misc]
        return self.box["summary"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _start_worker(tmp_path: Path, address: str, hook: Path, log) -> subprocess.Popen:  # type: ignore[no-untyped-def,type-arg]
    dask_exe = str(Path(sys.executable).with_name("dask"))
    return subprocess.Popen([dask_exe, "worker", address, "--nthreads", "1", "--no-dashboard", "--preload",
                             str(hook)], stdout=log, stderr=log, env=dict(os.environ, NUMBA_NUM_THREADS="1"),
                            cwd=tmp_path, start_new_session=True)


@contextlib.contextmanager
def _dask_cluster(tmp_path: Path, hook: Path, n_workers: int = 2):  # type: ignore[no-untyped-def]
    """``dask scheduler`` and ``dask worker`` processes on 127.0.0.1, as users start them (plus the hook)."""
    dask_exe = str(Path(sys.executable).with_name("dask"))
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs: list[subprocess.Popen] = []  # type: ignore[type-arg]
    log = open(tmp_path / "cluster.log", "wb")  # noqa: SIM115 - closed below
    try:
        procs.append(subprocess.Popen([dask_exe, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                                       "--no-dashboard"], stdout=log, stderr=log, cwd=tmp_path,
                                      start_new_session=True))
        procs += [_start_worker(tmp_path, address, hook, log) for _ in range(n_workers)]
        from distributed import Client

        def add() -> None:  # one more worker, once it has joined
            n = len(client.nthreads())
            procs.append(_start_worker(tmp_path, address, hook, log))
            client.wait_for_workers(n + 1, timeout=600)

        with Client(address, timeout="600s") as client:  # generous: a loaded machine starts workers slowly
            client.wait_for_workers(n_workers, timeout=600)
            yield address, procs, add
    finally:
        for p in reversed(procs):
            with contextlib.suppress(ProcessLookupError):
                os.killpg(p.pid, signal.SIGTERM)
        for p in reversed(procs):
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(p.pid, signal.SIGKILL)
                p.wait()
        log.close()


def test_local_cluster_survives_losing_all_its_workers(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                       capfd: pytest.CaptureFixture) -> None:
    import dask

    plan = _plan(n=12, chunk_size=2)  # 6 chunks
    local = run_sweep(plan, tmp_path / "local").table
    out = tmp_path / "dask"
    with _hook(tmp_path, monkeypatch) as (markers, hook), dask.config.set({"distributed.worker.preload": [str(hook)]}):
        run = _Background(plan, out, workers=2, worker_timeout=600.0)  # restarts are slow on a loaded machine
        _wait_until(lambda: len({pid for _, pid in _started(markers)}) == 2, "both workers to start a chunk")
        held = _started(markers)
        for pid in {pid for _, pid in held}:
            os.kill(pid, signal.SIGKILL)  # both workers at once, each in the middle of a chunk
        assert not _parts(out) & {c for c, _ in held}  # they really held unfinished chunks
        (markers / "hold").unlink()
        summary = run.result()  # the cluster restarts its workers, which run the lost chunks again
    assert summary.executor.startswith("dask") and "2 workers" in summary.executor
    pd.testing.assert_frame_equal(local, summary.table, check_exact=True)
    rerun = {c for c, pid in _started(markers)[len(held):] if pid not in {p for _, p in held}}
    assert {c for c, _ in held} <= rerun
    err = capfd.readouterr().err
    assert "ERROR" not in err and "Traceback" not in err, err


def test_cluster_workers_lost_one_then_all(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                           capfd: pytest.CaptureFixture) -> None:
    plan = _plan(n=12, chunk_size=2)  # 6 chunks
    local = run_sweep(plan, tmp_path / "local").table
    with _hook(tmp_path, monkeypatch) as (markers, hook), _dask_cluster(tmp_path, hook) as (address, procs, add):
        # one worker killed (with its nanny) in the middle of a chunk: the other one computes it
        run = _Background(plan, tmp_path / "one", scheduler=address)
        _wait_until(lambda: len({pid for _, pid in _started(markers)}) == 2, "both workers to start a chunk")
        victim_chunk, victim = _started(markers)[0]
        os.killpg(os.getpgid(victim), signal.SIGKILL)
        assert victim_chunk not in _parts(tmp_path / "one")
        (markers / "hold").unlink()
        got = run.result()
        assert address in got.executor and "2 workers" in got.executor
        pd.testing.assert_frame_equal(local, got.table, check_exact=True)
        assert any(c == victim_chunk and pid != victim for c, pid in _started(markers))

        # the last worker killed too, and none comes back: the sweep stops after the timeout
        for p in markers.glob("start-*"):
            p.unlink()
        (markers / "hold").touch()
        out = tmp_path / "all"
        run = _Background(plan, out, scheduler=address, worker_timeout=2.0)
        _wait_until(lambda: len(_started(markers)) == 1, "the last worker to start a chunk")
        [(held_chunk, last)] = _started(markers)
        os.killpg(os.getpgid(last), signal.SIGKILL)
        (markers / "hold").unlink()
        with pytest.raises(SweepError, match=r"all Dask workers were lost and none came back within 2 s.*--resume"):
            run.result()
        assert held_chunk not in _parts(out) and len(_parts(out)) < len(plan.chunks)
        add()  # a worker comes back: the same sweep resumes and completes
        resumed = run_sweep(plan, out, scheduler=address, resume=True)
    pd.testing.assert_frame_equal(local, resumed.table, check_exact=True)
    err = capfd.readouterr().err
    assert "ERROR" not in err and "Traceback" not in err, err


# --------------------------------------------------------------------------- resume and the store

def _sweep_args(out: Path, n: int, chunk: int) -> list[str]:
    args = ["sweep", "--preset", "default", "--param", STIFF.format(n=n), "--chunk-size", str(chunk),
            "--out", str(out), "--quiet"]
    for s in SHORT:
        args += ["--set", s]
    return args


def test_resume_after_a_kill_gives_the_uninterrupted_table(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    n, chunk = 12, 2  # 6 chunks; the process is killed while it computes its third
    out = tmp_path / "killed"
    with _hook(tmp_path, monkeypatch, hold_after=2) as (markers, hook):
        code = (f"import runpy, sys; runpy.run_path({str(hook)!r}); from hydroact.cli import main; "
                f"sys.exit(main({_sweep_args(out, n, chunk)!r}))")
        with open(tmp_path / "stderr.txt", "wb") as err:
            proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.DEVNULL, stderr=err)
        try:
            # the third chunk's compiled stage is held; the chunks before it are stored meanwhile (the local
            # executor finishes and stores a chunk while the next one computes)
            _wait_until(lambda: (len(_started(markers)) == 3 and len(_parts(out)) == 2) or proc.poll() is not None,
                        "the third chunk")
            assert proc.poll() is None, (tmp_path / "stderr.txt").read_text()
            started = [c for c, _ in _started(markers)]
            # a second sweep into the same folder is refused while the first one runs
            with pytest.raises(SweepError, match=f"in use by another sweep \\(process {proc.pid}\\)"):
                run_sweep(plan_sweep("default", [STIFF.format(n=n)], overrides=list(SHORT), chunk_size=chunk), out,
                          resume=True)
            proc.send_signal(signal.SIGKILL)
        finally:
            proc.wait()
    assert proc.returncode == -signal.SIGKILL
    assert _parts(out) == set(started[:2])  # the first two chunks were stored, the third was not
    assert not (out / "results.parquet").exists()
    (out / "parts" / ".chunk-00005.parquet.12345.tmp").write_bytes(b"partial")  # as if killed mid-write
    assert main(_sweep_args(out, n, chunk) + ["--resume"]) == 0
    assert not list((out / "parts").glob(".*.tmp"))
    resumed = pd.read_parquet(out / "results.parquet")
    assert main(_sweep_args(tmp_path / "straight", n, chunk)) == 0
    straight = pd.read_parquet(tmp_path / "straight" / "results.parquet")
    pd.testing.assert_frame_equal(resumed, straight, check_exact=True)
    assert list(resumed["point"]) == list(range(n))
    assert (out / "results.csv").read_bytes() == (tmp_path / "straight" / "results.csv").read_bytes()


def _silent_flip(path: Path) -> bytes:
    """``path``'s bytes with one byte flipped such that pyarrow still reads the table, with other values."""
    import io

    import pyarrow.parquet as pq

    data = path.read_bytes()
    original = pq.read_table(io.BytesIO(data)).to_pandas()
    for i in range(4, len(data) - 8):
        changed = bytearray(data)
        changed[i] ^= 0x10
        try:
            df = pq.read_table(io.BytesIO(bytes(changed))).to_pandas()
        except Exception:  # noqa: BLE001 - that flip is caught by the reader already
            continue
        if df.shape == original.shape and list(df["point"]) == list(original["point"]) and not df.equals(original):
            return bytes(changed)
    raise AssertionError("no silent flip found")


def test_a_part_with_a_flipped_byte_is_computed_again(tmp_path: Path) -> None:
    plan = _plan(n=6, chunk_size=2)
    out = tmp_path / "o"
    first = run_sweep(plan, out).table
    part = out / "parts" / "chunk-00001.parquet"
    size = part.stat().st_size
    part.write_bytes(_silent_flip(part))  # same size, still a valid table: only the checksum can tell
    assert part.stat().st_size == size
    (out / "parts" / "chunk-00002.sha256").unlink()  # as if killed between a part and its checksum
    again = run_sweep(plan, out, resume=True)
    assert again.rejected_parts == (1, 2) and again.n_computed == 4
    assert "failed" in again.text() and "computed again" in again.text()
    pd.testing.assert_frame_equal(first, again.table, check_exact=True)
    # and one flipped after the parts were checked is refused when the tables are assembled
    part.write_bytes(_silent_flip(part))
    from hydroact.studies import store

    with pytest.raises(SweepError, match=r"chunk-00001.parquet is missing or changed.*--resume"):
        store.assemble_results(out, len(plan.chunks), plan.keys, plan.n_points, plan.experiments)
    pd.testing.assert_frame_equal(pd.read_parquet(out / "results.parquet"), first, check_exact=True)  # untouched


def test_a_sweep_killed_during_start_up_can_be_run_again_or_resumed(tmp_path: Path) -> None:
    plan = _plan(n=4, chunk_size=2)
    straight = run_sweep(plan, tmp_path / "straight").table
    for name, resume in (("fresh", False), ("resumed", True)):
        out = tmp_path / name
        (out / "parts").mkdir(parents=True)  # what a kill before meta.json leaves
        (out / ".lock").touch()
        (out / ".meta.json.999.tmp").write_text("{")
        pd.testing.assert_frame_equal(run_sweep(plan, out, resume=resume).table, straight, check_exact=True)


def test_disk_full_names_the_file_and_leaves_no_half_results(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import errno

    from hydroact.studies import store

    plan = _plan(n=6, chunk_size=2)
    out = tmp_path / "o"
    real_csv = pd.DataFrame.to_csv

    def full(self, path, *a, **kw):  # type: ignore[no-untyped-def]
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr(pd.DataFrame, "to_csv", full)
    with pytest.raises(SweepError, match=r"cannot write .*results\.csv: No space left on device; neither"):
        run_sweep(plan, out)
    assert not (out / "results.parquet").exists() and not (out / "results.csv").exists()
    assert not list(out.glob(".*.tmp")) and len(_parts(out)) == 3
    monkeypatch.setattr(pd.DataFrame, "to_csv", real_csv)
    # and a part that cannot be written: the ones before it stay, resume completes
    real_write = store.write_atomic

    def full_part(path, write):  # type: ignore[no-untyped-def]
        if path.name == "chunk-00001.parquet":
            raise OSError(errno.ENOSPC, "No space left on device")
        real_write(path, write)

    monkeypatch.setattr(store, "write_atomic", full_part)
    with pytest.raises(SweepError, match=r"cannot write .*chunk-00001\.parquet: No space left on device.*--resume"):
        run_sweep(plan, tmp_path / "p")
    assert _parts(tmp_path / "p") == {0}
    monkeypatch.setattr(store, "write_atomic", real_write)
    table = run_sweep(plan, out, resume=True).table
    pd.testing.assert_frame_equal(table, run_sweep(plan, tmp_path / "p", resume=True).table, check_exact=True)
    assert (out / "results.parquet").exists() and (out / "results.csv").exists()


def test_huge_sweeps_are_refused_from_the_spec_counts(monkeypatch: pytest.MonkeyPatch) -> None:
    from hydroact.studies import grid

    def never(*a: object, **kw: object) -> None:
        raise AssertionError("a value was converted or validated")

    monkeypatch.setattr(grid, "read_config", never)
    monkeypatch.setattr(grid, "_to_si", never)
    with pytest.raises(SweepError, match=r"has 1000000000 points .*limit of 1000000.*--max-points"):
        plan_sweep("default", ["piston.mass=lin:0.1:1:1000000000"])
    with pytest.raises(SweepError, match=r"has 2000000 points \(2 x 1000000\)"):
        plan_sweep("default", ["piston.mass=[1, 2]", "load.mass=uniform:1:2"], samples=1_000_000)
    with pytest.raises(SweepError, match=r"has 6 points .*limit of 5"):
        plan_sweep("default", ["piston.mass=[1, 2]", "load.mass=lin:1:2:3"], max_points=5)
    monkeypatch.undo()
    assert plan_sweep("default", ["piston.mass=[1, 2]", "load.mass=lin:1:2:3"], max_points=6).n_points == 6


def test_resume_of_a_finished_sweep_and_of_a_different_sweep(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    plan = _plan(n=4, chunk_size=2)
    first = run_sweep(plan, tmp_path / "o").table
    again = run_sweep(plan, tmp_path / "o", resume=True)
    assert again.n_computed == 0
    pd.testing.assert_frame_equal(first, again.table, check_exact=True)
    with pytest.raises(SweepError, match="different sweep"):
        run_sweep(_plan(n=5, chunk_size=2), tmp_path / "o", resume=True)
    with pytest.raises(SweepError, match="different sweep"):
        run_sweep(plan_sweep("default", [STIFF.format(n=4)], chunk_size=2), tmp_path / "o", resume=True)


# --------------------------------------------------------------------------- command line

def _cli_error(argv: list[str], capsys: pytest.CaptureFixture) -> str:
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err
    return err


def test_cli_errors_are_one_line_with_exit_code_2(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = str(tmp_path / "o")
    assert "unknown spec 'lgo'" in _cli_error(["sweep", "--param", "piston.mass=lgo:1:2:3", "--out", out], capsys)
    assert "N must be >= 1" in _cli_error(["sweep", "--param", "piston.mass=lin:1:2:0", "--out", out], capsys)
    assert "did you mean 'stiffness'" in _cli_error(
        ["sweep", "--param", "accumulators.stifness=log:1e4:1e8:3", "--out", out], capsys)
    assert "wrong dimension" in _cli_error(["sweep", "--param", "piston.mass=[1 m]", "--out", out], capsys)
    assert "--param" in _cli_error(["sweep", "--out", out], capsys)
    assert "unknown preset" in _cli_error(["sweep", "--preset", "nope", "--param", "piston.mass=1", "--out", out],
                                          capsys)
    (tmp_path / "o").mkdir()
    (tmp_path / "o" / "something.txt").write_text("x")
    msg = _cli_error(["sweep", "--param", "piston.mass=1", "--out", out], capsys)
    assert "exists and is not empty" in msg and "--resume" in msg
    assert "no meta.json" in _cli_error(["sweep", "--param", "piston.mass=1", "--out", out, "--resume"], capsys)
    msg = _cli_error(["sweep", "--param", "piston.mass=1", "--out", out + "3", "--scheduler", "nonsense"], capsys)
    assert "cannot use the Dask scheduler 'nonsense'" in msg and "tcp://HOST:PORT" in msg
    msg = _cli_error(["sweep", "--param", "piston.mass=lin:0.1:1:1000000000", "--out", out + "4"], capsys)
    assert "1000000000 points" in msg and "--max-points" in msg
    msg = _cli_error(["sweep", "--param", "piston.mass=lin:1:2:6", "--max-points", "5", "--out", out + "5"], capsys)
    assert "6 points" in msg and "limit of 5" in msg
    assert "--worker-timeout" in _cli_error(["sweep", "--param", "piston.mass=1", "--worker-timeout", "0",
                                             "--out", out + "6"], capsys)
    assert not any((tmp_path / f"o{i}").exists() for i in (3, 4, 5, 6))
    assert "not allowed with" in _cli_error(["sweep", "--param", "piston.mass=1", "--out", out + "2", "--workers", "2",
                                     "--scheduler", "tcp://127.0.0.1:1"], capsys)


def test_cli_sweep_prints_a_summary(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "o"
    argv = ["sweep", "--param", "piston.mass=[0.3, 0.5]", "--experiment", "step", "--out", str(out)]
    for s in SHORT:
        argv += ["--set", s]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "2 points: 2 ok, 0 failed" in text and "points/s" in text and str(out) in text
    df = pd.read_parquet(out / "results.parquet")
    assert not any(c.startswith("disturbance.") for c in df.columns)
    assert "step.rise_time" in df.columns


def test_a_chunk_that_cannot_run_is_reported_and_retried_on_resume(tmp_path: Path,
                                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    from hydroact.studies import executors

    plan = _plan(n=6, chunk_size=2)
    real = executors._compute_chunk

    def flaky(work):  # type: ignore[no-untyped-def]
        if work.chunk_id == 1:
            raise MemoryError("no memory for this chunk")
        return real(work)

    monkeypatch.setattr(executors, "_compute_chunk", flaky)
    with pytest.raises(SweepError, match=r"1 chunk\(s\) \(2 points\).*--resume"):
        run_sweep(plan, tmp_path / "o")
    assert len(list((tmp_path / "o" / "parts").glob("chunk-*.parquet"))) == 2
    monkeypatch.setattr(executors, "_compute_chunk", real)
    resumed = run_sweep(plan, tmp_path / "o", resume=True)
    assert resumed.n_computed == 2
    pd.testing.assert_frame_equal(resumed.table, run_sweep(plan, tmp_path / "straight").table, check_exact=True)


def test_experiment_keys_and_initial_position_can_be_swept(tmp_path: Path) -> None:
    # points differ in the experiment and in the command table: run in separate batches, same numbers
    plan = plan_sweep("default", ["experiment.step.amplitude=[2 mm, 5 mm]", "piston.initial_position=[0, 1 mm]"],
                      overrides=list(SHORT), experiments="step", chunk_size=4)
    df = run_sweep(plan, tmp_path / "o").table
    assert (df["status"] == "ok").all() and len(df) == 4
    cfg = read_config("default", list(SHORT))
    for _, row in df.iterrows():
        act = cfg.actuator.with_values(**{"piston.initial_position": row["piston.initial_position"]})
        exp = hydroact.Step(**{**{f: getattr(cfg.experiments["step"], f) for f in ("duration", "sample_time",
                                                                                    "start_time")},
                               "amplitude": row["experiment.step.amplitude"]})
        ref = hydroact.simulate(act, exp, STUDY_SOLVER).metrics()
        assert row["step.rise_time"] == pytest.approx(ref["rise_time"], rel=1e-12)
        assert row["step.peak_pressure_1"] == pytest.approx(ref["peak_pressure_1"], rel=1e-12)


def test_a_point_commanded_beyond_its_own_stroke_fails_with_the_reason(tmp_path: Path) -> None:
    # each swept value alone is valid; only the combination 25 mm stroke / 20 mm step is not
    # (the command would sit 20 mm from mid-stroke, the stroke ends at 12.5 mm)
    plan = plan_sweep("default", ["piston.stroke=[25 mm, 100 mm]", "experiment.step.amplitude=[5 mm, 20 mm]"],
                      overrides=list(SHORT), experiments="step")
    df = run_sweep(plan, tmp_path / "o").table
    for _, row in df.iterrows():
        beyond = abs(row["experiment.step.amplitude"]) >= 0.5 * row["piston.stroke"]
        assert (row["status"] == "failed") == beyond
        if beyond:
            assert "experiment.step.amplitude" in row["reason"] and "stroke" in row["reason"]
            assert math.isnan(row["step.peak_pressure_1"])
    assert (df["status"] == "failed").sum() == 1


class _Stacked:
    """Results on one grid under one experiment as the (n_runs, n_times) signal rows metrics.summaries reads."""

    def __init__(self, results: list) -> None:  # type: ignore[type-arg]
        self.t, self.experiment = results[0].t, results[0].experiment
        self.actuator, self.actuators = results[0].actuator, [r.actuator for r in results]
        self.atol = np.stack([r.atol for r in results])  # the solver tolerances: the settling check's noise floors
        self._results = results

    def __getitem__(self, name: str) -> np.ndarray:
        return np.stack([r[name] for r in self._results])


def test_batch_metrics_equal_the_single_result_metrics_bit_for_bit() -> None:
    from hydroact.metrics import summaries, summary

    cfg = read_config("default", list(SHORT))
    acts = [cfg.actuator.with_values(**{"accumulators.stiffness": k}) for k in (1e4, 1e6, 1e8)]
    cases = [(acts, cfg.experiments["step"]), (acts, cfg.experiments["disturbance"]),
             ([a.with_values(**{"piston.initial_position": 2e-3}) for a in acts],
              hydroact.Step(amplitude=-3e-3, start_time=5e-3, duration=0.05)),
             (acts, hydroact.SquareWave(duration=0.05, frequency=20.0, amplitude=5e-3))]
    for batch_acts, exp in cases:
        results = hydroact.simulate_batch(batch_acts, exp).results
        batch = summaries(_Stacked([r.metric_signals for r in results]))
        compiled = hydroact.simulate_batch(batch_acts, exp, output="metrics").metrics
        assert compiled is not None and list(compiled) == list(batch)
        for i, res in enumerate(results):
            single = summary(res)
            assert list(single) == list(batch)
            for k, v in single.items():
                assert v == compiled[k][i] or (math.isnan(v) and math.isnan(compiled[k][i])), (exp, k)
                assert v == batch[k][i] or (math.isnan(v) and math.isnan(batch[k][i])), (exp, k)
