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


def test_local_and_dask_local_cluster_give_identical_tables(tmp_path: Path) -> None:
    plan = _plan(n=12, chunk_size=2)
    local = run_sweep(plan, tmp_path / "local").table
    dask = run_sweep(plan, tmp_path / "dask", workers=2)
    assert dask.executor.startswith("dask") and "2 workers" in dask.executor
    pd.testing.assert_frame_equal(local, dask.table, check_exact=True)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextlib.contextmanager
def _dask_cluster(tmp_path: Path, n_workers: int = 2):  # type: ignore[no-untyped-def]
    """``dask scheduler`` and ``dask worker`` processes on 127.0.0.1, as users start them."""
    dask_exe = str(Path(sys.executable).with_name("dask"))
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    procs: list[subprocess.Popen] = []  # type: ignore[type-arg]
    log = open(tmp_path / "cluster.log", "wb")
    try:
        procs.append(subprocess.Popen([dask_exe, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                                       "--no-dashboard"], stdout=log, stderr=log, env=env, cwd=tmp_path,
                                      start_new_session=True))
        for _ in range(n_workers):
            procs.append(subprocess.Popen([dask_exe, "worker", address, "--nthreads", "1", "--no-dashboard"],
                                          stdout=log, stderr=log, env=env, cwd=tmp_path, start_new_session=True))
        from distributed import Client

        with Client(address, timeout="60s") as client:
            client.wait_for_workers(n_workers, timeout=60)
        yield address, procs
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


def test_sweep_on_a_dask_cluster_started_like_users_do(tmp_path: Path) -> None:
    with _dask_cluster(tmp_path) as (address, _):
        plan = _plan(n=8, chunk_size=2)
        got = run_sweep(plan, tmp_path / "remote", scheduler=address)
        assert address in got.executor and "2 workers" in got.executor
        pd.testing.assert_frame_equal(run_sweep(plan, tmp_path / "local").table, got.table, check_exact=True)


def test_a_lost_worker_loses_no_points(tmp_path: Path) -> None:
    plan = plan_sweep("default", [STIFF.format(n=600)], chunk_size=3)  # full-length experiments, 200 chunks
    parts = tmp_path / "remote" / "parts"
    with _dask_cluster(tmp_path) as (address, procs):
        box: dict[str, object] = {}

        def go() -> None:
            try:
                box["summary"] = run_sweep(plan, tmp_path / "remote", scheduler=address)
            except BaseException as exc:  # reported by the main thread
                box["error"] = exc

        th = threading.Thread(target=go)
        th.start()
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and th.is_alive():
            if parts.is_dir() and sum(1 for _ in parts.glob("chunk-*.parquet")) >= 2:
                break
            time.sleep(0.002)
        n_at_kill = sum(1 for _ in parts.glob("chunk-*.parquet"))
        os.killpg(procs[-1].pid, signal.SIGKILL)  # the worker and its nanny, abruptly
        th.join(timeout=300)
        assert not th.is_alive()
        from distributed import Client

        with Client(address, timeout="30s") as client:
            assert len(client.scheduler_info()["workers"]) == 1  # the killed worker is gone
    assert "error" not in box, box.get("error")
    assert n_at_kill < len(plan.chunks)
    got = box["summary"].table  # type: ignore[attr-defined]
    pd.testing.assert_frame_equal(run_sweep(plan, tmp_path / "local").table, got, check_exact=True)


# --------------------------------------------------------------------------- resume

def _sweep_args(out: Path, n: int, chunk: int) -> list[str]:
    return ["sweep", "--preset", "default", "--param", STIFF.format(n=n), "--chunk-size", str(chunk),
            "--out", str(out), "--quiet"]


def test_resume_after_a_kill_gives_the_uninterrupted_table(tmp_path: Path) -> None:
    n, chunk = 300, 3  # full-length experiments, 100 chunks: a few seconds
    out = tmp_path / "killed"
    parts = out / "parts"
    with open(tmp_path / "stderr.txt", "wb") as err:
        proc = subprocess.Popen([sys.executable, "-m", "hydroact", *_sweep_args(out, n, chunk)],
                                stdout=subprocess.DEVNULL, stderr=err)
        try:
            deadline = time.monotonic() + 120
            while time.monotonic() < deadline and proc.poll() is None:
                if parts.is_dir() and any(parts.glob("chunk-*.parquet")):
                    break
                time.sleep(0.002)
            proc.send_signal(signal.SIGKILL)
        finally:
            proc.wait()
    assert proc.returncode == -signal.SIGKILL, (tmp_path / "stderr.txt").read_text()
    done_at_kill = len(list(parts.glob("chunk-*.parquet")))
    assert 1 <= done_at_kill < n // chunk
    assert not (out / "results.parquet").exists()
    (parts / ".chunk-00099.parquet.12345.tmp").write_bytes(b"partial")  # as if killed mid-write
    assert main(_sweep_args(out, n, chunk)[:-1] + ["--quiet", "--resume"]) == 0
    assert not list(parts.glob(".*.tmp"))
    resumed = pd.read_parquet(out / "results.parquet")
    assert main(_sweep_args(tmp_path / "straight", n, chunk)) == 0
    straight = pd.read_parquet(tmp_path / "straight" / "results.parquet")
    pd.testing.assert_frame_equal(resumed, straight, check_exact=True)
    assert list(resumed["point"]) == list(range(n))
    assert (out / "results.csv").read_bytes() == (tmp_path / "straight" / "results.csv").read_bytes()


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
    real = executors.run_chunk

    def flaky(task, chunk_id, indices, values):  # type: ignore[no-untyped-def]
        if chunk_id == 1:
            raise MemoryError("no memory for this chunk")
        return real(task, chunk_id, indices, values)

    monkeypatch.setattr(executors, "run_chunk", flaky)
    with pytest.raises(SweepError, match=r"1 chunk\(s\) \(2 points\).*--resume"):
        run_sweep(plan, tmp_path / "o")
    assert len(list((tmp_path / "o" / "parts").glob("chunk-*.parquet"))) == 2
    monkeypatch.setattr(executors, "run_chunk", real)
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
