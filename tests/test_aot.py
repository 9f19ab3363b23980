"""The ahead-of-time compiled core: equal to the JIT bit for bit, or not used at all.

The core is built once per session (``hydroact compile``, in a temporary cache folder);
that takes 10-20 s with numba's cache warm, about a minute more when it is cold. The
reference everywhere is the JIT path (numba's dispatchers), run in the same process.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from hydroact import aot
from hydroact.config import read_config
from hydroact.model import assembly
from hydroact.simulate import Rodas4, Rodas5P, Tsit5Rodas4, light_outputs_of, simulate

LINUX = sys.platform.startswith("linux")  # the user cache folder moves with XDG_CACHE_HOME
NO_COMPILER_LINE = "error: no C compiler found; hydroact runs as before (JIT)\n"


def _env(xdg: Path, **extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != aot.ENV_OFF}
    return {**env, "XDG_CACHE_HOME": str(xdg), **extra}


def _cli(args: list[str], env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "hydroact", *args], capture_output=True, text=True, env=env,
                          timeout=900)


@pytest.fixture(scope="session")
def built(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The XDG cache folder holding a core built by ``hydroact compile``."""
    if not LINUX:
        pytest.skip("the tests move the user cache folder with XDG_CACHE_HOME (Linux)")
    from hydroact.aot.build import compiler_available

    if not compiler_available():
        pytest.skip("no C compiler on this machine: the ahead-of-time core cannot be built (the JIT runs)")
    xdg = tmp_path_factory.mktemp("xdg")
    proc = _cli(["compile"], _env(xdg))
    assert proc.returncode == 0, proc.stderr
    cores = xdg / "hydroact" / "aot"
    [folder] = [p for p in cores.iterdir() if p.name.startswith("core-")]
    [ext] = [p for p in folder.iterdir() if p.name.startswith("hydroact_core_")]
    assert proc.stdout.splitlines()[-1].endswith(str(ext))  # says where
    assert sorted(p.name for p in cores.iterdir()) == [folder.name]  # no temporary folder left
    return xdg


@pytest.fixture()
def core(built: Path, monkeypatch: pytest.MonkeyPatch) -> aot.Core:
    monkeypatch.setenv("XDG_CACHE_HOME", str(built))
    monkeypatch.delenv(aot.ENV_OFF, raising=False)
    found = aot.find_core()
    assert found is not None
    return found


@pytest.fixture(autouse=True)
def _same_backend_after() -> Iterator[None]:
    """The process runs what it ran before the test (the JIT: see conftest.py)."""
    saved = list(aot._decided)
    yield
    aot._use(saved[0] if saved else None)
    aot._decided[:] = saved


def _runs(c: aot.Core | None, monkeypatch: pytest.MonkeyPatch) -> None:
    """Make this process run the core ``c`` (``None``: the JIT), with the assembly caches empty."""
    aot._use(c)
    assembly._REST_CACHE.clear()
    assembly._PARTS_CACHE.clear()


def _both(fn, c: aot.Core, monkeypatch: pytest.MonkeyPatch) -> Iterator[object]:
    for which in (c, None):
        _runs(which, monkeypatch)
        assert aot.active() is (which is not None)
        yield fn()


CASES = [("default", "step", Rodas4()), ("default", "disturbance", Rodas4()), ("default", "square", Rodas4()),
         ("robot_joint", "step", Rodas4()), ("robot_joint", "disturbance", Rodas4()),
         ("default", "step", Tsit5Rodas4()), ("robot_joint", "square", Tsit5Rodas4(rtol=1e-4)),
         ("default", "disturbance", Rodas5P(rtol=1e-7)), ("robot_joint", "step", Rodas5P())]


@pytest.mark.parametrize("preset, experiment, solver", CASES, ids=lambda v: v if isinstance(v, str) else "")
def test_a_simulation_on_the_core_equals_the_jit_bit_for_bit(preset: str, experiment: str, solver: Rodas4,
                                                             core: aot.Core, monkeypatch: pytest.MonkeyPatch) -> None:
    cfg = read_config(preset)
    exp = cfg.experiments[experiment]

    def run() -> tuple:
        r = simulate(cfg.actuator, exp, solver)
        s = r.stats
        asm = assembly.assemble(cfg.actuator, exp)
        return (r.states, r.outputs, light_outputs_of(asm, r.states), r.metrics(), asm.y0,
                (s.accepted_steps, s.rejected_steps, s.rhs_evaluations, s.jacobians, s.domain_rejections,
                 s.explicit_steps, s.switches, s.termination))

    aot_run, jit_run = _both(run, core, monkeypatch)
    for a, j in zip(aot_run[:5], jit_run[:5]):
        if isinstance(a, dict):
            assert a.keys() == j.keys()
            for k in a:
                assert np.array_equal(a[k], j[k], equal_nan=True), k
        else:
            assert a.shape == j.shape and np.array_equal(a, j)
    assert aot_run[5] == jit_run[5]


def test_what_the_core_does_not_hold_runs_on_the_jit_beside_it(core: aot.Core,
                                                                monkeypatch: pytest.MonkeyPatch) -> None:
    from hydroact.simulate import Ros34PW2, simulate_batch

    cfg = read_config("default")
    exp = cfg.experiments["step"]

    def run() -> list[np.ndarray]:
        out = [simulate(cfg.actuator, exp, Ros34PW2()).states]
        for solver in (Rodas4(), Rodas5P()):
            batch = simulate_batch([cfg.actuator, cfg.actuator.with_values(**{"load.mass": 2.0})], exp, solver)
            out += [r.states for r in batch.results]  # type: ignore[union-attr]
        return out

    aot_run, jit_run = _both(run, core, monkeypatch)
    assert len(aot_run) == 5 and all(np.array_equal(a, j) for a, j in zip(aot_run, jit_run))


def _inputs() -> dict[str, object]:
    from hydroact.model import layout as L
    from hydroact.model.equilibrium import residual_scales, start_point

    cfg = read_config("robot_joint", ["controller.ki=20"])  # the integrator state in the search too
    act = cfg.actuator
    asm = assembly.assemble(act, cfg.experiments["step"])
    p, tab, free = asm.params.copy(), asm.table, asm.implicit
    p[L.K_PRESCRIBED] = 0.0
    row, lo, hi = residual_scales(act, p, free, asm.scale)
    start = start_point(act, p, tab, act.piston.initial_position, 0.25)
    return dict(act=act, asm=asm, p=p, tab=tab, free=free, row=row, lo=lo, hi=hi, start=start, L=L)


def _exports(d: dict) -> dict[str, object]:
    """Every function the core exports, called through the stand-ins on the same inputs."""
    L = d["L"]
    steady, rhs, physics, rodas = (aot.lazy(m) for m in ("model.steady", "model.rhs", "physics", "solver.rodas"))
    p, tab, free, row, lo, hi, start, asm = (d[k] for k in ("p", "tab", "free", "row", "lo", "hi", "start", "asm"))
    out: dict[str, object] = {}
    out["solve_rest"] = steady.solve_rest(p, tab, start, free, row, asm.scale, lo, hi, 1e-12)
    y = start.copy()
    out["newton"] = (steady.newton(y, p, tab, free, row, asm.scale, lo, hi, np.zeros(free.size), 0.0, 1e-10, 8), y)
    out["bracket_rest"] = steady.bracket_rest(p, tab, start, L.X, lo[int(np.nonzero(free == L.X)[0][0])],
                                              hi[int(np.nonzero(free == L.X)[0][0])])
    r = np.empty(free.size)
    out["rest_residual"] = (steady.rest_residual(start, p, tab, free, row, np.empty(L.N_STATES), r), r)
    dy, o = np.empty(L.N_STATES), np.empty(L.N_OUTPUTS)
    rhs.evaluate(0.01, asm.y0 + 1e-3 * asm.scale, asm.params, tab, 0.005, dy, o, True)
    out["evaluate"] = (dy, o)
    dy2 = np.empty(L.N_STATES)
    rhs.rhs(0.01, asm.y0 + 1e-3 * asm.scale, asm.params, tab, 0.005, dy2)
    out["rhs"] = dy2
    out["orifice_flow"] = [physics.orifice_flow(1e-6, dp, 0.7, 860.0, 1e5) for dp in (-2e7, -1.0, 0.0, 3e3, 2e7)]
    y_out = np.empty((asm.times.size, L.N_STATES))
    # the settling integration of the rest-state search: the integrator's defaults, a backward start
    expl = np.array([i for i in range(L.Z, L.N_STATES) if i not in set(free.tolist())], dtype=np.int64)
    out["integrate"] = (rodas.integrate(p, tab, start, np.array([0.0]), np.array([-0.5, 0.0]), free, expl, 1e-7,
                                        1e-9 * asm.scale, asm.scale, 1e-6, np.inf, 100_000, y_out[:1]), y_out[:1])
    states = np.ascontiguousarray(np.tile(asm.y0, (7, 1)) + np.linspace(0, 1e-2, 7)[:, None] * asm.scale)
    times, mids = np.linspace(0.0, 0.03, 7), np.full(7, 0.015)
    light, full = np.empty((7, 4)), np.empty((7, L.N_OUTPUTS))
    rhs.evaluate_light(times, states, asm.params, tab, mids, light)
    rhs.evaluate_outputs(times, states, asm.params, tab, mids, full)
    out["rows"] = (light, full)
    # not the layout the core takes (Fortran order): the JIT runs it, with the same result
    f_out = np.asfortranarray(np.empty((7, 4)))
    rhs.evaluate_light(times, np.asfortranarray(states), asm.params, tab, mids, f_out)
    out["fortran"] = f_out
    return out


def _equal(a: object, b: object) -> bool:
    if isinstance(a, (tuple, list)):
        return type(a) is type(b) and len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b))
    if isinstance(a, np.ndarray):
        return isinstance(b, np.ndarray) and a.dtype == b.dtype and np.array_equal(a, b, equal_nan=True)
    same_kind = type(a) is type(b) or {type(a), type(b)} <= {int, float, np.float64, np.int64}
    return same_kind and (a == b or (a != a and b != b))


def test_every_export_equals_its_jit_function(core: aot.Core, monkeypatch: pytest.MonkeyPatch) -> None:
    d = _inputs()
    aot_out, jit_out = _both(lambda: _exports(d), core, monkeypatch)
    assert aot_out.keys() == jit_out.keys()
    for k in aot_out:
        assert _equal(aot_out[k], jit_out[k]), k
    assert aot_out["solve_rest"][0] == 0 and aot_out["integrate"][0][0] == 0  # converged, succeeded: compared runs
    assert all(v == jit_out["orifice_flow"][i] for i, v in enumerate(aot_out["orifice_flow"]))


def test_with_a_core_every_export_comes_from_it(core: aot.Core) -> None:
    aot._use(core)
    for mod, names in aot._ADAPTERS.items():
        for name in names:
            fn = getattr(aot.lazy(mod), name)
            assert not hasattr(fn, "py_func") and fn.__module__ == "hydroact.aot", (mod, name)  # not numba's
    aot._use(None)
    assert hasattr(aot.lazy("solver.rodas5").integrate5, "py_func")


def test_the_core_records_the_modules_constants(core: aot.Core) -> None:
    from hydroact.model import control_laws, steady
    from hydroact.solver import rodas, rosw

    mods = {"solver.rodas": rodas, "solver.rosw": rosw, "model.steady": steady, "model.control_laws": control_laws}
    for mod, names in aot.CONSTANTS.items():
        for n in names:
            assert core.constants[mod][n] == getattr(mods[mod], n), (mod, n)


@pytest.mark.parametrize("args", [["-e", "step"], ["-e", "disturbance"], ["-e", "square"],
                                  ["-e", "step", "--rtol", "1e-7"]], ids=" ".join)  # the last: Rodas5P
def test_a_warm_simulate_command_on_the_core_loads_no_numba_and_prints_the_same_json(built: Path,
                                                                                  args: list[str]) -> None:
    code = ("import io, sys, contextlib; from hydroact.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()) as out: main(['simulate', *sys.argv[1:], '--json'])\n"
            "sys.stdout.write(str(sorted(m for m in ('numba', 'scipy', 'pint') if m in sys.modules)) + '\\n')\n"
            "sys.stdout.write(out.getvalue())")
    runs = {}
    for label, extra in (("jit", {aot.ENV_OFF: "1"}), ("aot", {})):  # the first run fills the unit cache too
        proc = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                              env=_env(built, **extra), timeout=600, check=True)
        runs[label] = proc.stdout.split("\n", 1)
    assert runs["aot"][0] == "[]" and "numba" in runs["jit"][0]
    assert runs["aot"][1] == runs["jit"][1] and json.loads(runs["aot"][1])["metrics"]


def _package_copy(tmp_path: Path) -> Path:
    """The compiled sources the key covers, copied (a package tree whose sources a test may change)."""
    src = Path(aot.__file__).resolve().parent.parent
    root = tmp_path / "pkg"
    for rel in aot.EXPORTED_SOURCES:
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src / rel, root / rel)
    return root


def test_a_core_of_other_sources_is_never_used(core: aot.Core, tmp_path: Path) -> None:
    root = _package_copy(tmp_path)
    assert aot.find_core(root=root) is not None  # the same sources: the same key
    for rel in ("physics.py", "solver/rodas.py", "aot/exports.py"):
        text = (root / rel).read_text()
        (root / rel).write_text(text + "\n# changed\n")
        assert aot.find_core(root=root) is None, rel  # a callee's change counts too
        (root / rel).write_text(text)
    assert aot.find_core(root=root) is not None


def test_a_core_for_another_installation_or_cpu_is_never_used(core: aot.Core,
                                                              monkeypatch: pytest.MonkeyPatch) -> None:
    cpu = aot.host_cpu()
    monkeypatch.setattr(aot, "host_cpu", lambda: {**cpu, "features": cpu["features"].replace("+", "-", 1)})
    assert aot.find_core() is None
    monkeypatch.setattr(aot, "host_cpu", lambda: cpu)
    assert aot.find_core() is not None
    monkeypatch.setenv("NUMBA_OPT", "1")  # numba compiles differently: so would the core
    assert aot.find_core() is None


def _damage(folder: Path, how: str) -> None:
    manifest = folder / "manifest.json"
    [ext] = [p for p in folder.iterdir() if p.name.startswith("hydroact_core_")]
    if how == "truncated":
        ext.write_bytes(ext.read_bytes()[: ext.stat().st_size // 2])
    elif how == "one byte changed":
        data = bytearray(ext.read_bytes())
        data[len(data) // 2] ^= 0xFF
        ext.write_bytes(bytes(data))
    elif how == "no extension":
        ext.unlink()
    elif how == "no manifest":
        manifest.unlink()
    elif how == "manifest cut":
        manifest.write_text(manifest.read_text()[:40])
    elif how == "manifest of another key":
        m = json.loads(manifest.read_text())
        m["key"] = "0" * 64
        manifest.write_text(json.dumps(m))
    elif how == "extension renamed":
        m = json.loads(manifest.read_text())
        m["file"] = "../" + m["file"]
        manifest.write_text(json.dumps(m))


@pytest.mark.parametrize("how", ["intact", "truncated", "one byte changed", "no extension", "no manifest",
                                 "manifest cut", "manifest of another key", "extension renamed"])
def test_a_damaged_or_partial_core_is_ignored(how: str, core: aot.Core, tmp_path: Path,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    copy = tmp_path / "cores" / core.folder.name
    shutil.copytree(core.folder, copy)
    _damage(copy, how)
    found = aot.find_core(folder=tmp_path / "cores")
    assert (found is not None) is (how == "intact")
    if found is not None:
        assert found.folder == copy


def test_no_aot_turns_the_core_off(core: aot.Core, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(aot.ENV_OFF, "1")
    aot._decided.clear()  # a new process
    assert aot.core() is None
    monkeypatch.delenv(aot.ENV_OFF)
    aot._decided.clear()
    assert aot.core() is not None
    monkeypatch.setenv("NUMBA_DISABLE_JIT", "1")  # the pure-Python run asked for
    aot._decided.clear()
    assert aot.core() is None


def test_compile_says_up_to_date_where_the_core_is(built: Path) -> None:
    proc = _cli(["compile"], _env(built))
    assert proc.returncode == 0 and proc.stderr == ""
    assert proc.stdout.startswith("the ahead-of-time core is up to date: ") and str(built) in proc.stdout


def test_without_a_c_compiler_compile_fails_in_one_line_and_simulate_runs(tmp_path: Path) -> None:
    env = _env(tmp_path / "xdg", CC="/nonexistent/cc")
    proc = _cli(["compile"], env)
    assert (proc.returncode, proc.stdout, proc.stderr) == (2, "", NO_COMPILER_LINE)
    proc = _cli(["simulate", "--json"], env)
    assert proc.returncode == 0 and json.loads(proc.stdout)["metrics"]["rise_time"] > 0
    assert not (tmp_path / "xdg" / "hydroact" / "aot").exists()


def test_a_build_without_a_c_compiler_raises_the_line_and_leaves_nothing(tmp_path: Path,
                                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    from hydroact.aot.build import NO_COMPILER, BuildError, build

    monkeypatch.setenv("CC", "/nonexistent/cc")
    with pytest.raises(BuildError, match=f"^{NO_COMPILER}$".replace("(", r"\(").replace(")", r"\)")):
        build(tmp_path / "cores")
    assert list((tmp_path / "cores").iterdir()) == []  # the temporary folder is gone


def test_a_cold_simulate_builds_the_core_after_the_run_unless_turned_off(tmp_path: Path,
                                                                         monkeypatch: pytest.MonkeyPatch,
                                                                         capsys: pytest.CaptureFixture[str]) -> None:
    from hydroact.aot import build as build_module
    from hydroact.cli import simulate as cli_simulate

    calls: list[int] = []
    monkeypatch.setattr(build_module, "build", lambda: calls.append(1) or build_module.Built(tmp_path, "k", 12.0,
                                                                                             True))
    monkeypatch.delenv(aot.ENV_OFF, raising=False)
    cli_simulate._build_core_after(False)  # numba's cache was warm: nothing
    assert calls == []
    cli_simulate._build_core_after(True)
    assert calls == [1] and f"built {tmp_path} in 12 s" in capsys.readouterr().err
    monkeypatch.setenv(aot.ENV_OFF, "1")
    cli_simulate._build_core_after(True)
    assert calls == [1]
    monkeypatch.delenv(aot.ENV_OFF)

    def fails() -> None:
        raise build_module.BuildError(build_module.NO_COMPILER)

    monkeypatch.setattr(build_module, "build", fails)
    cli_simulate._build_core_after(True)  # a note, no error
    assert capsys.readouterr().err.endswith(f"note: {build_module.NO_COMPILER}\n")


def test_old_cores_and_leftovers_of_interrupted_builds_are_pruned(tmp_path: Path) -> None:
    from hydroact.aot.build import prune

    root = tmp_path / "cores"
    for i in range(5):
        (root / f"core-{i}").mkdir(parents=True)
        os.utime(root / f"core-{i}", (1000.0 + i, 1000.0 + i))  # core-4 the newest
    (root / ".build-old").mkdir()
    os.utime(root / ".build-old", (1000.0, 1000.0))
    (root / ".build-running").mkdir()  # a build in progress: young
    removed = prune(root, keep=2)
    assert sorted(p.name for p in removed) == [".build-old", "core-0", "core-1", "core-2"]
    assert sorted(p.name for p in root.iterdir()) == [".build-running", "core-3", "core-4"]


# --- the manifest steers nothing it was not built with ------------------------------------------------------


def test_the_constants_read_from_the_sources_are_the_modules(core: aot.Core) -> None:
    from hydroact.model import control_laws, steady
    from hydroact.solver import rodas, rosw

    mods = {"solver.rodas": rodas, "solver.rosw": rosw, "model.steady": steady, "model.control_laws": control_laws}
    read = aot.source_constants()
    for mod, names in aot.CONSTANTS.items():
        for n in names:
            value = getattr(mods[mod], n)
            assert read[mod][n] == value and type(read[mod][n]) is type(value), (mod, n)


def _edit(folder: Path, change: object, checksum: bool) -> None:
    """Apply ``change(manifest)`` to the core's manifest; with ``checksum``, its SHA-256 is made to match again."""
    path = folder / "manifest.json"
    m = json.loads(path.read_text())
    change(m)  # type: ignore[operator]
    if checksum:
        m["manifest_sha256"] = aot.manifest_digest(m)
    path.write_text(json.dumps(m))


def _bump(mod: str, name: str) -> object:
    """One digit of a recorded constant changed (a status text: one of its keys)."""
    def change(m: dict) -> None:
        v = m["constants"][mod][name]
        if isinstance(v, dict):
            v["dict"][0][0] += 1
        else:
            m["constants"][mod][name] = v + 1
    return change


_CONSTANT_EDITS = [(mod, n) for mod, names in aot.CONSTANTS.items() for n in names]


@pytest.mark.parametrize("checksum", [False, True], ids=["checksum stale", "checksum made to match"])
@pytest.mark.parametrize("mod, name", _CONSTANT_EDITS, ids=[n for _, n in _CONSTANT_EDITS])
def test_a_manifest_whose_constants_differ_from_the_jits_is_ignored(mod: str, name: str, checksum: bool,
                                                                   core: aot.Core, tmp_path: Path) -> None:
    copy = tmp_path / "cores" / core.folder.name
    shutil.copytree(core.folder, copy)
    assert aot.find_core(folder=tmp_path / "cores") is not None  # the copy itself is good
    _edit(copy, _bump(mod, name), checksum)
    assert aot.find_core(folder=tmp_path / "cores") is None


@pytest.mark.parametrize("field, value", [("python", "2.7"), ("cpu", {}), ("sha256", "0" * 64), ("layout", 1),
                                          ("constants", {})])
def test_every_entry_of_the_manifest_is_covered_by_its_checksum(field: str, value: object, core: aot.Core,
                                                               tmp_path: Path) -> None:
    copy = tmp_path / "cores" / core.folder.name
    shutil.copytree(core.folder, copy)
    _edit(copy, lambda m: m.__setitem__(field, value), checksum=False)
    assert aot.find_core(folder=tmp_path / "cores") is None
    _edit(copy, lambda m: m.pop("manifest_sha256"), checksum=False)
    assert aot.find_core(folder=tmp_path / "cores") is None


def test_an_edited_manifest_leaves_the_json_of_simulate_the_jits(built: Path, tmp_path: Path) -> None:
    xdg = tmp_path / "xdg"
    shutil.copytree(built, xdg)
    [folder] = [p for p in (xdg / "hydroact" / "aot").iterdir() if p.name.startswith("core-")]
    _edit(folder, _bump("model.control_laws", "KIND_FIXED_AREA"), checksum=True)
    runs = {label: _cli(["simulate", "--json"], _env(xdg, **extra))
            for label, extra in (("jit", {aot.ENV_OFF: "1"}), ("edited", {}))}
    for proc in runs.values():
        assert proc.returncode == 0 and "Traceback" not in proc.stderr, proc.stderr
    assert runs["edited"].stdout == runs["jit"].stdout and json.loads(runs["jit"].stdout)["metrics"]


def _paths(node: object, prefix: tuple = ()) -> list[tuple]:
    """Every leaf of a JSON document, as a path of keys and indices."""
    if isinstance(node, dict):
        return [p for k, v in node.items() for p in _paths(v, (*prefix, k))]
    if isinstance(node, list):
        return [p for i, v in enumerate(node) for p in _paths(v, (*prefix, i))]
    return [prefix]


def test_any_one_edit_of_the_manifest_turns_the_core_off(core: aot.Core, tmp_path: Path) -> None:
    """Fuzzing the manifest: one leaf changed (checksum made to match or not) never leaves the core in use."""
    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st

    copy = tmp_path / "cores" / core.folder.name
    shutil.copytree(core.folder, copy)
    original = json.loads((copy / "manifest.json").read_text())
    leaves = [p for p in _paths(original) if p != ("manifest_sha256",)]

    def changed(value: object, how: int) -> object:
        if isinstance(value, bool):
            return not value
        if isinstance(value, (int, float)):
            return [value + 1, value - 1, -value - 1, float(value) + 0.5, str(value)][how % 5]
        return [str(value) + "0", str(value)[:-1], 0, None, ""][how % 5]

    @settings(max_examples=60, derandomize=True, deadline=None, database=None,
              suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
    @given(path=st.sampled_from(leaves), how=st.integers(0, 4), checksum=st.booleans())
    def one_edit(path: tuple, how: int, checksum: bool) -> None:
        m = json.loads(json.dumps(original))
        *head, last = path
        node = m
        for k in head:
            node = node[k]
        node[last] = changed(node[last], how)
        if checksum:
            m["manifest_sha256"] = aot.manifest_digest(m)
        (copy / "manifest.json").write_text(json.dumps(m))
        assert aot.find_core(folder=tmp_path / "cores") is None, (path, node[last], checksum)

    one_edit()
    (copy / "manifest.json").write_text(json.dumps(original))
    assert aot.find_core(folder=tmp_path / "cores") is not None  # the untouched manifest: used
