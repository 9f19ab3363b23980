"""The ahead-of-time compiled core: what one simulation runs, loaded without numba.

A warm ``hydroact simulate`` spends most of its time importing numba and loading numba's
registries before any of its own code runs. An extension module built once from the same
compiled functions (:mod:`hydroact.aot.build`, with ``numba.pycc``) needs only numpy. This
module finds such a core and hands out its entry points; it never imports numba and never
builds anything.

A core is used only when it was built from exactly what the JIT would run now. Its key
(:func:`core_key`) is a digest of the compiled sources (the modules of
:data:`hydroact.jitcache.COMPILED_MODULES` and the three modules of this package), the numba, llvmlite and
numpy installations, the Python ABI, the ``NUMBA_*`` environment and the CPU as numba's JIT
sees it (name, features and target triple, which the build passes to the compiler, so that
the core's machine code is the JIT's: results are equal bit for bit). A core folder holds
the extension, named for its key, and a manifest with the key and the extension's SHA-256;
a folder whose manifest or file does not match (stale, damaged, half written) is ignored. The
manifest carries a SHA-256 of its own content, its CPU and Python entries must be this
process's, and the constants it records must equal the ones the JIT's modules define (read from
their sources, which the key covers, without importing them): a manifest edited by hand or
damaged never steers a run.

Everything goes through :func:`lazy`: ``lazy("solver.rodas")`` stands for
:mod:`hydroact.solver.rodas`. With a matching core, the names the core exports (entry points
with the signatures and return values of the compiled functions, and the module constants
recorded when it was built) come from the core; every other name, and everything when there
is no core, comes from the module itself, imported on first use: the JIT path is the
reference and the fallback. ``HYDROACT_NO_AOT=1`` turns the core off. An entry point called
with arrays of another type or layout than the core was built for runs the JIT function.
"""

from __future__ import annotations

import ast
import hashlib
import importlib
import json
import os
import re
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from ..jitcache import COMPILED_MODULES, sources_digest

__all__ = ["ENV_OFF", "EXPORTED_SOURCES", "LazyModule", "active", "cache_root", "core", "core_dir", "core_key",
           "disabled", "find_core", "lazy", "manifest_digest", "module_name", "source_constants"]

#: Environment variable that turns the ahead-of-time core off (any value but "", "0").
ENV_OFF = "HYDROACT_NO_AOT"
#: Sources whose content the core's key covers, relative to the package.
EXPORTED_SOURCES = (*COMPILED_MODULES, "aot/__init__.py", "aot/build.py", "aot/exports.py")
#: Version of the folder layout and manifest (2: the manifest checksums itself).
LAYOUT = 2

_PACKAGE = Path(__file__).resolve().parent.parent
_MANIFEST = "manifest.json"


def disabled() -> bool:
    """Whether the core is turned off: ``HYDROACT_NO_AOT`` set, or numba's JIT disabled (pure Python run).

    Returns
    -------
    bool
    """
    return (os.environ.get(ENV_OFF, "") not in ("", "0")
            or os.environ.get("NUMBA_DISABLE_JIT", "") not in ("", "0"))


def _installation(name: str) -> str:
    """Where package ``name`` is installed and which version (found, not imported)."""
    import importlib.util

    spec = importlib.util.find_spec(name)
    if spec is None or spec.origin is None:
        return f"{name}: absent"
    folder = Path(spec.origin).parent
    parts = [name, str(folder)]
    for rel in ("__init__.py", "_version.py", "version.py"):  # any (re)install rewrites them
        try:
            st = (folder / rel).stat()
            digest = hashlib.sha256((folder / rel).read_bytes()).hexdigest()
            parts += [rel, str(st.st_size), str(st.st_mtime_ns), digest]
        except OSError:
            pass
    return " ".join(parts)


def host_cpu() -> dict[str, str]:
    """The CPU as numba's JIT compiles for it: LLVM's host name and features (or ``NUMBA_CPU_*``), the triple.

    Returns
    -------
    dict
        ``name``, ``features`` and ``triple``.
    """
    import llvmlite.binding as ll  # LLVM only (no numba): about 45 ms

    name = os.environ.get("NUMBA_CPU_NAME") or ll.get_host_cpu_name()
    features = os.environ.get("NUMBA_CPU_FEATURES")
    if features is None:
        try:
            features = ll.get_host_cpu_features().flatten()
        except RuntimeError:  # as numba: LLVM cannot tell on this platform
            features = ""
    return {"name": name, "features": features, "triple": ll.get_process_triple()}


def core_key(root: Path = _PACKAGE, sources: Sequence[str] = EXPORTED_SOURCES,
             cpu: dict[str, str] | None = None) -> str:
    """The key of the core that matches the current sources, installation and CPU.

    Parameters
    ----------
    root : Path
        Package folder.
    sources : sequence of str
        The compiled sources, relative to ``root``.
    cpu : dict, optional
        :func:`host_cpu`, if the caller has it already.

    Returns
    -------
    str
        Hex digest.
    """
    import importlib.machinery

    cpu = host_cpu() if cpu is None else cpu
    parts = [
        f"layout {LAYOUT}",
        sources_digest(Path(root), sources),
        *(_installation(n) for n in ("numba", "llvmlite", "numpy")),
        sys.version,
        sys.implementation.cache_tag or "",
        importlib.machinery.EXTENSION_SUFFIXES[0],
        *(f"{k}={v}" for k, v in sorted(os.environ.items()) if k.startswith("NUMBA_")),
        cpu["name"], cpu["features"], cpu["triple"],
    ]
    return hashlib.sha256("\0".join(parts).encode()).hexdigest()


def cache_root() -> Path:
    """The folder of the cores: ``aot`` in the user cache folder (``platformdirs.user_cache_dir("hydroact")``).

    Returns
    -------
    Path
    """
    from platformdirs import user_cache_dir

    return Path(user_cache_dir("hydroact", appauthor=False)) / "aot"


def core_dir(key: str, root: Path | None = None) -> Path:
    """The folder of the core with ``key``.

    Parameters
    ----------
    key : str
        :func:`core_key`.
    root : Path, optional
        Folder of the cores (default :func:`cache_root`).

    Returns
    -------
    Path
    """
    return (cache_root() if root is None else Path(root)) / f"core-{key[:24]}"


def module_name(key: str) -> str:
    """The extension module's name for ``key`` (distinct per key, so that cores never share a name).

    Parameters
    ----------
    key : str
        :func:`core_key`.

    Returns
    -------
    str
    """
    return f"hydroact_core_{key[:16]}"


class Core:
    """A loaded core: the extension module, its folder, manifest and constants.

    Parameters
    ----------
    module : ModuleType
        The extension.
    folder : Path
        Its core folder.
    manifest : dict
        The folder's manifest.
    """

    def __init__(self, module: ModuleType, folder: Path, manifest: dict[str, Any]) -> None:
        self.module = module
        self.folder = folder
        self.manifest = manifest
        self.constants: dict[str, dict[str, Any]] = _constants_of(manifest)


def _constants_of(manifest: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """The constants a manifest records, decoded: module -> name -> value."""
    return {m: {k: _decode(v) for k, v in c.items()} for m, c in manifest["constants"].items()}


def _decode(value: Any) -> Any:
    """A constant as the manifest stores it (a dict as ``{"dict": [[key, value], ...]}``)."""
    if isinstance(value, dict):
        return {k: v for k, v in value["dict"]}
    return value


def manifest_digest(manifest: dict[str, Any]) -> str:
    """SHA-256 of a manifest's content, every entry but ``manifest_sha256`` itself (keys sorted).

    Parameters
    ----------
    manifest : dict
        A core's manifest.

    Returns
    -------
    str
        Hex digest.
    """
    body = {k: v for k, v in manifest.items() if k != "manifest_sha256"}
    return hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest()


def _source_value(text: str, name: str, depth: int = 0) -> Any:
    """Value of the module-level constant ``name`` as the source ``text`` assigns it (literals and other constants)."""
    m = re.search(rf"^{re.escape(name)}\s*(?::[^=\n]*)?=", text, re.M)
    if m is None or depth > 8:
        raise LookupError(name)
    lines = text[m.start():].splitlines()
    for n in range(1, min(len(lines), 80) + 1):  # the shortest run of lines that parses is the statement
        try:
            stmt = ast.parse("\n".join(lines[:n])).body[0]
            break
        except SyntaxError:
            continue
    else:
        raise LookupError(name)
    if not isinstance(stmt, (ast.Assign, ast.AnnAssign)) or stmt.value is None:
        raise LookupError(name)
    env = {node.id: _source_value(text, node.id, depth + 1) for node in ast.walk(stmt.value)
           if isinstance(node, ast.Name)}
    return eval(compile(ast.Expression(stmt.value), name, "eval"), {"__builtins__": {}}, env)


def source_constants(root: Path = _PACKAGE) -> dict[str, dict[str, Any]]:
    """The constants of :data:`CONSTANTS` as the JIT's modules under ``root`` define them, read from the sources.

    Parameters
    ----------
    root : Path
        Package folder.

    Returns
    -------
    dict
        module -> name -> value.

    Raises
    ------
    LookupError
        A constant that is not a plain assignment of literals and other constants.
    """
    out: dict[str, dict[str, Any]] = {}
    for mod, names in CONSTANTS.items():
        text = (Path(root) / (mod.replace(".", "/") + ".py")).read_text(encoding="utf-8")
        out[mod] = {n: _source_value(text, n) for n in names}
    return out


def _same(a: Any, b: Any) -> bool:
    """Equal with equal types all the way down (``True`` is not ``1``, ``1.0`` is not ``1``)."""
    if type(a) is not type(b):
        return False
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    return bool(a == b)


def find_core(root: Path = _PACKAGE, folder: Path | None = None) -> Core | None:
    """Load the core matching the sources under ``root``, if one is built; ``None`` otherwise.

    Parameters
    ----------
    root : Path
        Package folder whose sources the core must match.
    folder : Path, optional
        Folder of the cores (default :func:`cache_root`).

    Returns
    -------
    Core or None
        ``None`` when there is none, or it does not match (stale), or it is damaged or incomplete.
    """
    try:
        cpu = host_cpu()
        key = core_key(root, cpu=cpu)
        where = core_dir(key, folder)
        manifest = json.loads((where / _MANIFEST).read_text(encoding="utf-8"))
        if not (isinstance(manifest, dict) and manifest.get("layout") == LAYOUT and manifest.get("key") == key
                and manifest.get("manifest_sha256") == manifest_digest(manifest)
                and manifest.get("cpu") == cpu and manifest.get("python") == sys.version):
            return None
        if not _same(_constants_of(manifest), source_constants(root)):
            return None  # the adapters would read other constants than the JIT's: never
        name = module_name(key)
        path = where / manifest["file"]
        if path.name != manifest["file"] or not path.name.startswith(name + "."):
            return None
        if hashlib.sha256(path.read_bytes()).hexdigest() != manifest["sha256"]:
            return None  # damaged or half written: never load it (a bad extension can crash the process)
        import importlib.machinery
        import importlib.util

        loader = importlib.machinery.ExtensionFileLoader(name, str(path))
        spec = importlib.util.spec_from_file_location(name, str(path), loader=loader)
        if spec is None:
            return None
        module = importlib.util.module_from_spec(spec)
        loader.exec_module(module)
        if not all(hasattr(module, f) for f in _EXPORTS):
            return None
        return Core(module, where, manifest)
    except Exception:  # no core, no llvmlite, unreadable or malformed folder: the JIT runs
        return None


_decided: list[Core | None] = []  # the process's core, once looked for


def core() -> Core | None:
    """The core of this process, or ``None`` when there is none or it is turned off (decided once, at first use).

    Returns
    -------
    Core or None
    """
    if not _decided:
        _use(None if disabled() else find_core())
    return _decided[0]


def _use(c: Core | None) -> None:
    """Let this process run core ``c`` (``None``: the JIT); the stand-ins forget what they resolved."""
    _decided[:] = [c]
    for m in _STAND_INS:
        m._forget()


def active() -> bool:
    """Whether this process runs the ahead-of-time core.

    Returns
    -------
    bool
    """
    return core() is not None


# --- entry points --------------------------------------------------------------------------
# Each adapter takes the arguments of the compiled function it stands for and returns what it
# returns; the core's export takes the outputs as arrays (tuples are not exported).


def _ok(a: Any, dtype: type, ndim: int) -> bool:
    """``a`` is what the core was built for: a writeable C-contiguous ndarray of ``dtype`` and ``ndim``."""
    return (type(a) is np.ndarray and a.dtype == dtype and a.ndim == ndim and a.flags.c_contiguous
            and a.flags.writeable)


_F, _I = np.float64, np.int64


def _jit(module: str, name: str) -> Callable[..., Any]:
    return getattr(importlib.import_module(f"hydroact.{module}"), name)


def _integrate(c: Core) -> Callable[..., Any]:
    rodas = c.constants["solver.rodas"]

    def integrate(p: np.ndarray, tab: np.ndarray, y0: np.ndarray, t_out: np.ndarray, bounds: np.ndarray,
                  imp: np.ndarray, exl: np.ndarray, rtol: float, atol: np.ndarray, scale: np.ndarray,
                  h_init: float, h_max: float, max_steps: int, y_out: np.ndarray, use_analytic: bool = True,
                  method: int = rodas["RODAS4"]) -> tuple[int, float, np.ndarray, np.ndarray]:
        if not (_ok(p, _F, 1) and _ok(tab, _F, 2) and _ok(y0, _F, 1) and _ok(t_out, _F, 1) and _ok(bounds, _F, 1)
                and _ok(imp, _I, 1) and _ok(exl, _I, 1) and _ok(atol, _F, 1) and _ok(scale, _F, 1)
                and _ok(y_out, _F, 2)):
            return _jit("solver.rodas", "integrate")(p, tab, y0, t_out, bounds, imp, exl, rtol, atol, scale, h_init,
                                                      h_max, max_steps, y_out, use_analytic, method)
        y_last = np.empty(y0.size)
        stats = np.empty(rodas["N_STATS"], dtype=_I)
        info = np.empty(2)
        c.module.integrate(p, tab, y0, t_out, bounds, imp, exl, float(rtol), atol, scale, float(h_init),
                           float(h_max), int(max_steps), y_out, bool(use_analytic), int(method), y_last, stats, info)
        return int(info[0]), float(info[1]), y_last, stats

    return integrate


def _integrate5(c: Core) -> Callable[..., Any]:
    n_stats = c.constants["solver.rodas"]["N_STATS"]

    def integrate5(p: np.ndarray, tab: np.ndarray, y0: np.ndarray, t_out: np.ndarray, bounds: np.ndarray,
                   imp: np.ndarray, exl: np.ndarray, rtol: float, atol: np.ndarray, scale: np.ndarray,
                   h_init: float, h_max: float, max_steps: int, y_out: np.ndarray,
                   use_analytic: bool = True) -> tuple[int, float, np.ndarray, np.ndarray]:
        if not (_ok(p, _F, 1) and _ok(tab, _F, 2) and _ok(y0, _F, 1) and _ok(t_out, _F, 1) and _ok(bounds, _F, 1)
                and _ok(imp, _I, 1) and _ok(exl, _I, 1) and _ok(atol, _F, 1) and _ok(scale, _F, 1)
                and _ok(y_out, _F, 2)):
            return _jit("solver.rodas5", "integrate5")(p, tab, y0, t_out, bounds, imp, exl, rtol, atol, scale,
                                                        h_init, h_max, max_steps, y_out, use_analytic)
        y_last = np.empty(y0.size)
        stats = np.empty(n_stats, dtype=_I)
        info = np.empty(2)
        c.module.integrate5(p, tab, y0, t_out, bounds, imp, exl, float(rtol), atol, scale, float(h_init),
                            float(h_max), int(max_steps), y_out, bool(use_analytic), y_last, stats, info)
        return int(info[0]), float(info[1]), y_last, stats

    return integrate5


def _solve_rest(c: Core) -> Callable[..., Any]:
    def solve_rest(p: np.ndarray, tab: np.ndarray, guess: np.ndarray, free: np.ndarray, row: np.ndarray,
                   scale: np.ndarray, lo: np.ndarray, hi: np.ndarray, tol: float) -> tuple[int, np.ndarray, float, int]:
        if not (_ok(p, _F, 1) and _ok(tab, _F, 2) and _ok(guess, _F, 1) and _ok(free, _I, 1) and _ok(row, _F, 1)
                and _ok(scale, _F, 1) and _ok(lo, _F, 1) and _ok(hi, _F, 1)):
            return _jit("model.steady", "solve_rest")(p, tab, guess, free, row, scale, lo, hi, tol)
        y = np.empty(guess.size)
        info = np.empty(3)
        c.module.solve_rest(p, tab, guess, free, row, scale, lo, hi, float(tol), y, info)
        return int(info[0]), y, float(info[1]), int(info[2])

    return solve_rest


def _newton(c: Core) -> Callable[..., Any]:
    def newton(y: np.ndarray, p: np.ndarray, tab: np.ndarray, free: np.ndarray, row: np.ndarray, scale: np.ndarray,
               lo: np.ndarray, hi: np.ndarray, shift: np.ndarray, lam_rest: float, tol: float,
               max_iter: int) -> tuple[int, float, int]:
        if not (_ok(y, _F, 1) and _ok(p, _F, 1) and _ok(tab, _F, 2) and _ok(free, _I, 1) and _ok(row, _F, 1)
                and _ok(scale, _F, 1) and _ok(lo, _F, 1) and _ok(hi, _F, 1) and _ok(shift, _F, 1)):
            return _jit("model.steady", "newton")(y, p, tab, free, row, scale, lo, hi, shift, lam_rest, tol, max_iter)
        info = np.empty(3)
        c.module.newton(y, p, tab, free, row, scale, lo, hi, shift, float(lam_rest), float(tol), int(max_iter), info)
        return int(info[0]), float(info[1]), int(info[2])

    return newton


def _bracket_rest(c: Core) -> Callable[..., Any]:
    def bracket_rest(p: np.ndarray, tab: np.ndarray, guess: np.ndarray, outer: int, lo: float,
                     hi: float) -> tuple[bool, np.ndarray]:
        if not (_ok(p, _F, 1) and _ok(tab, _F, 2) and _ok(guess, _F, 1)):
            return _jit("model.steady", "bracket_rest")(p, tab, guess, outer, lo, hi)
        y = np.empty(guess.size)
        found = c.module.bracket_rest(p, tab, guess, int(outer), float(lo), float(hi), y)
        return bool(found), y

    return bracket_rest


def _rest_residual(c: Core) -> Callable[..., Any]:
    def rest_residual(y: np.ndarray, p: np.ndarray, tab: np.ndarray, free: np.ndarray, row: np.ndarray,
                      dy: np.ndarray, r: np.ndarray) -> float:
        if not (_ok(y, _F, 1) and _ok(p, _F, 1) and _ok(tab, _F, 2) and _ok(free, _I, 1) and _ok(row, _F, 1)
                and _ok(dy, _F, 1) and _ok(r, _F, 1)):
            return _jit("model.steady", "rest_residual")(y, p, tab, free, row, dy, r)
        return float(c.module.rest_residual(y, p, tab, free, row, dy, r))

    return rest_residual


def _evaluate(c: Core) -> Callable[..., Any]:
    def evaluate(t: float, y: np.ndarray, p: np.ndarray, tab: np.ndarray, t_seg: float, dy: np.ndarray,
                 out: np.ndarray, want_out: bool) -> None:
        if not (_ok(y, _F, 1) and _ok(p, _F, 1) and _ok(tab, _F, 2) and _ok(dy, _F, 1) and _ok(out, _F, 1)):
            return _jit("model.rhs", "evaluate")(t, y, p, tab, t_seg, dy, out, want_out)
        c.module.evaluate(float(t), y, p, tab, float(t_seg), dy, out, bool(want_out))
        return None

    return evaluate


def _rhs(c: Core) -> Callable[..., Any]:
    def rhs(t: float, y: np.ndarray, p: np.ndarray, tab: np.ndarray, t_seg: float, dy: np.ndarray) -> None:
        if not (_ok(y, _F, 1) and _ok(p, _F, 1) and _ok(tab, _F, 2) and _ok(dy, _F, 1)):
            return _jit("model.rhs", "rhs")(t, y, p, tab, t_seg, dy)
        c.module.rhs(float(t), y, p, tab, float(t_seg), dy)
        return None

    return rhs


def _rows(name: str) -> Callable[[Core], Callable[..., Any]]:
    """Adapter of a compiled loop over the rows of ``states`` (``evaluate_light``, ``evaluate_outputs``)."""
    def make(c: Core) -> Callable[..., Any]:
        fn = getattr(c.module, name)

        def rows(times: np.ndarray, states: np.ndarray, p: np.ndarray, tab: np.ndarray, mids: np.ndarray,
                 out: np.ndarray) -> None:
            if not (_ok(times, _F, 1) and _ok(states, _F, 2) and _ok(p, _F, 1) and _ok(tab, _F, 2)
                    and _ok(mids, _F, 1) and _ok(out, _F, 2)):
                return _jit("model.rhs", name)(times, states, p, tab, mids, out)
            fn(times, states, p, tab, mids, out)
            return None

        rows.__name__ = rows.__qualname__ = name
        return rows

    return make


def _orifice_flow(c: Core) -> Callable[..., Any]:
    def orifice_flow(area: float, dp: float, cd: float, rho: float, p_lam: float) -> float:
        return float(c.module.orifice_flow(float(area), float(dp), float(cd), float(rho), float(p_lam)))

    return orifice_flow


#: module -> name -> adapter factory: everything the core exports (the build exports the same names).
_ADAPTERS: dict[str, dict[str, Callable[[Core], Callable[..., Any]]]] = {
    "solver.rodas": {"integrate": _integrate},
    "solver.rodas5": {"integrate5": _integrate5},
    "model.steady": {"solve_rest": _solve_rest, "newton": _newton, "bracket_rest": _bracket_rest,
                     "rest_residual": _rest_residual},
    "model.rhs": {"evaluate": _evaluate, "rhs": _rhs, "evaluate_light": _rows("evaluate_light"),
                  "evaluate_outputs": _rows("evaluate_outputs")},
    "physics": {"orifice_flow": _orifice_flow},
}
_EXPORTS = tuple(n for names in _ADAPTERS.values() for n in names)
#: module -> the constants the build records (read by the callers of the entry points).
CONSTANTS: dict[str, tuple[str, ...]] = {
    "solver.rodas": ("RODAS4", "AUTO", "SUCCESS", "STATUS_TEXT", "N_STATS"),
    "solver.rosw": ("DEFAULT_REUSE", "MAX_REUSE"),
    "model.steady": ("CONVERGED",),
    "model.control_laws": ("KIND_FIXED_AREA",),
}


_STAND_INS: list[LazyModule] = []
_MISSING = object()


class LazyModule:
    """Stands for ``hydroact.<name>``: the core's entry points and constants, everything else from the module.

    A name is resolved on its first use and kept (an attribute of the stand-in, as fast to read as
    a module's), so a later change of the module's attribute (a test's monkeypatch) is not seen.

    Parameters
    ----------
    name : str
        Module path inside the package, e.g. ``"solver.rodas"``.
    """

    def __init__(self, name: str) -> None:
        self._name = name
        _STAND_INS.append(self)

    def _forget(self) -> None:
        for attr in [a for a in vars(self) if a != "_name"]:
            delattr(self, attr)

    def __getattr__(self, attr: str) -> Any:
        if attr.startswith("__"):
            raise AttributeError(attr)
        c = core()
        value: Any = _MISSING
        if c is not None:
            make = _ADAPTERS.get(self._name, {}).get(attr)
            consts = c.constants.get(self._name, {})
            if make is not None:
                value = make(c)
            elif attr in consts:
                value = consts[attr]
        if value is _MISSING:
            value = getattr(importlib.import_module(f"hydroact.{self._name}"), attr)
        setattr(self, attr, value)
        return value

    def __repr__(self) -> str:
        return f"<hydroact.{self._name}, {'ahead-of-time core' if active() else 'JIT'}>"


def lazy(name: str) -> LazyModule:
    """A stand-in for ``hydroact.<name>`` that imports nothing until a name is used (see the module docstring).

    Parameters
    ----------
    name : str
        Module path inside the package, e.g. ``"solver.rodas"``.

    Returns
    -------
    LazyModule
    """
    return LazyModule(name)
