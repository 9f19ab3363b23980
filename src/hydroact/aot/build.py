"""Build the ahead-of-time compiled core (:mod:`hydroact.aot`) with ``numba.pycc``.

This is the one module of hydroact that uses ``numba.pycc``, which numba deprecates (it
warns with a ``NumbaPendingDeprecationWarning``). Should it go or fail, the build fails
with a one-line reason and everything runs on numba's JIT as before: the JIT path is the
reference, the core only a faster start for it.

The build runs in a child process (``python -m hydroact.aot.build``), so that pycc's
compiler state and numba's JIT stay out of the caller, into a temporary folder beside the
cores; the caller checks what it built (the child's key must be the caller's), writes the
manifest (the key, the extension's SHA-256, the constants the adapters read) and moves the
folder into place in one rename. The child compiles for the CPU numba's JIT compiles for:
pycc would otherwise take the CPU model's default features rather than the host's, which
differ, e.g. on a virtual machine that hides some, and the machine code, with the
integrator's FMA contraction, could differ from the JIT's in the last bit.

Built by ``hydroact compile`` and once after a ``hydroact simulate`` that compiled the JIT
code (a cold start, about a minute; the core then takes 10-20 s more, most of which is the
C compilation and linking of the extension); never at import time.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from . import CONSTANTS, LAYOUT, cache_root, core_dir, core_key, find_core, manifest_digest, module_name

__all__ = ["KEEP", "NO_COMPILER", "BuildError", "Built", "build", "compiler_available", "main", "prune"]

#: What a build without a working C compiler says.
NO_COMPILER = "no C compiler found; hydroact runs as before (JIT)"
_EXIT_NO_COMPILER = 3
_EXIT_STALE = 4
_INFO = "build.json"
#: Cores kept in the cache folder (the newest; see :func:`prune`).
KEEP = 8
_TIMEOUT = 3600  # [s]: a cold numba compile takes about a minute, the core 10-20 s more


class BuildError(Exception):
    """The core could not be built (the reason in one line); the JIT path runs as before."""


@dataclass(frozen=True)
class Built:
    """What :func:`build` did.

    Attributes
    ----------
    path : Path
        The core's extension file.
    key : str
        Its key (:func:`hydroact.aot.core_key`).
    seconds : float
        Time the build took [s] (0 when the core was there already).
    built : bool
        False when a matching core was there already.
    """

    path: Path
    key: str
    seconds: float
    built: bool


def compiler_available() -> bool:
    """Whether the C compiler pycc would use (``CC`` or Python's own) compiles a small program (imports numba).

    Returns
    -------
    bool
    """
    import warnings

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            from numba.pycc.platform import external_compiler_works

            return bool(external_compiler_works())
    except Exception:  # no setuptools, pycc gone: no way to build
        return False


def _constants() -> dict[str, dict[str, object]]:
    import importlib

    out: dict[str, dict[str, object]] = {}
    for mod, names in CONSTANTS.items():
        m = importlib.import_module(f"hydroact.{mod}")
        out[mod] = {}
        for n in names:
            v = getattr(m, n)
            out[mod][n] = {"dict": [[k, x] for k, x in v.items()]} if isinstance(v, dict) else v
    return out


def _compile(out: Path, key: str) -> int:
    """The child: compile the exports into ``out`` (exit status: 0, or no compiler, or stale sources)."""
    if core_key() != key:
        return _EXIT_STALE
    fresh = None
    if os.environ.get("NUMBA_CACHE_DIR"):
        # a cache moved out of the package is not kept consistent with the sources (hydroact.jitcache):
        # compile from the sources, or a stale cache would live on in the core
        fresh = tempfile.mkdtemp(prefix="hydroact-aot-numba-")
        os.environ["NUMBA_CACHE_DIR"] = fresh
    try:
        return _compile_exports(out, key)
    finally:
        if fresh is not None:
            shutil.rmtree(fresh, ignore_errors=True)


def _compile_exports(out: Path, key: str) -> int:
    import warnings

    warnings.simplefilter("ignore")  # pycc's pending deprecation, setuptools' distutils notes
    from numba.pycc.platform import external_compiler_works

    if not external_compiler_works():
        return _EXIT_NO_COMPILER
    from numba.core import codegen
    from numba.pycc import CC

    from .exports import SIGNATURES

    # the JIT's CPU features, not the CPU model's defaults (see the module docstring)
    codegen.AOTCPUCodegen._customize_tm_features = lambda self: self._get_host_cpu_features()
    cc = CC(module_name(key))
    cc.output_dir = str(out)
    cc.target_cpu = "host"
    cc.verbose = False
    for name, (fn, sig) in SIGNATURES.items():
        cc.export(name, sig)(fn)
    cc.compile()
    from . import host_cpu

    info = {"key": key, "constants": _constants(), "cpu": host_cpu()}
    (out / _INFO).write_text(json.dumps(info), encoding="utf-8")
    return 0


def build(folder: Path | None = None, force: bool = False) -> Built:
    """Build the core matching the current sources (unless it is there), atomically.

    Parameters
    ----------
    folder : Path, optional
        Folder of the cores (default :func:`hydroact.aot.cache_root`).
    force : bool
        Build again even if a matching core is there.

    Returns
    -------
    Built

    Raises
    ------
    BuildError
        No C compiler (:data:`NO_COMPILER`), or the build failed (its last error line).
    """
    root = cache_root() if folder is None else Path(folder)
    key = core_key()
    dest = core_dir(key, root)
    found = None if force else find_core(folder=root)
    if found is not None:
        return Built(found.folder / found.manifest["file"], key, 0.0, False)
    t0 = time.perf_counter()
    try:
        root.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=".build-", dir=root))
    except OSError as exc:
        raise BuildError(f"cannot write the core to {root}: {exc.strerror or exc}") from None
    try:
        env = {k: v for k, v in os.environ.items() if k != "PYTHONWARNINGS"}
        try:
            proc = subprocess.run([sys.executable, "-m", "hydroact.aot.build", str(tmp), key], env=env,
                                  capture_output=True, text=True, timeout=_TIMEOUT)
        except subprocess.TimeoutExpired:
            raise BuildError(f"building the ahead-of-time core took more than {_TIMEOUT} s; stopped") from None
        if proc.returncode == _EXIT_NO_COMPILER:
            raise BuildError(NO_COMPILER)
        if proc.returncode == _EXIT_STALE:
            raise BuildError("the sources changed during the build; run it again")
        if proc.returncode != 0:
            lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
            raise BuildError(f"building the ahead-of-time core failed: {lines[-1] if lines else proc.returncode}")
        info = json.loads((tmp / _INFO).read_text(encoding="utf-8"))
        ext = [p for p in tmp.iterdir() if p.name.startswith(module_name(key) + ".")]
        if info.get("key") != key or len(ext) != 1:
            raise BuildError("building the ahead-of-time core failed: unexpected output")
        manifest = {"layout": LAYOUT, "key": key, "file": ext[0].name,
                    "sha256": hashlib.sha256(ext[0].read_bytes()).hexdigest(), "constants": info["constants"],
                    "cpu": info["cpu"], "python": sys.version}
        manifest["manifest_sha256"] = manifest_digest(manifest)
        (tmp / _INFO).unlink()
        (tmp / "manifest.json").write_text(json.dumps(manifest, indent=1), encoding="utf-8")
        if dest.exists():  # forced, or damaged: out of the way (a running process keeps its open file)
            if not force and find_core(folder=root) is not None:  # another process built it meanwhile
                return Built(dest / ext[0].name, key, time.perf_counter() - t0, False)
            old = Path(tempfile.mkdtemp(prefix=".old-", dir=root))
            os.replace(dest, old / "core")
            shutil.rmtree(old, ignore_errors=True)
        try:
            os.rename(tmp, dest)  # atomic: a reader sees no folder or a complete one
        except OSError:
            if find_core(folder=root) is None:  # not another process's complete core
                raise
    except OSError as exc:
        raise BuildError(f"cannot write the core to {root}: {exc.strerror or exc}") from None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    prune(root)
    return Built(dest / ext[0].name, key, time.perf_counter() - t0, True)


def prune(root: Path, keep: int = KEEP, stale_after: float = 3600.0) -> list[Path]:
    """Remove all but the ``keep`` newest cores under ``root``, and what interrupted builds left.

    Every change of the compiled sources (or of numba, numpy, Python) makes a new core of about
    1 MB; another installation whose core goes simply runs on the JIT until it builds one again.

    Parameters
    ----------
    root : Path
        Folder of the cores.
    keep : int
        Cores kept.
    stale_after : float
        Age after which a temporary folder (``.build-*``, ``.old-*``) is a leftover [s].

    Returns
    -------
    list of Path
        The folders removed.
    """
    removed: list[Path] = []
    try:
        entries = [(p.stat().st_mtime, p) for p in Path(root).iterdir() if p.is_dir()]
    except OSError:
        return removed
    cores = sorted((e for e in entries if e[1].name.startswith("core-")), reverse=True)
    old = [p for _, p in cores[keep:]]
    now = time.time()
    old += [p for m, p in entries if p.name.startswith((".build-", ".old-")) and now - m > stale_after]
    for p in old:
        shutil.rmtree(p, ignore_errors=True)
        if not p.exists():
            removed.append(p)
    return removed


def main(argv: list[str] | None = None) -> int:
    """The child process of :func:`build`: ``python -m hydroact.aot.build FOLDER KEY``.

    Parameters
    ----------
    argv : list of str, optional
        ``[FOLDER, KEY]`` (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit status.
    """
    folder, key = sys.argv[1:] if argv is None else argv
    return _compile(Path(folder), key)


if __name__ == "__main__":
    raise SystemExit(main())
