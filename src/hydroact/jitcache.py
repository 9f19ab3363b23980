"""numba's on-disk cache kept consistent with every compiled source, not only each function's own.

numba checks a cached function against the source file that defines it and no other. Our
compiled functions inline or call functions of other modules (the physics into the
right-hand side, the model into the integrators and the batch metrics), so after an edit of
``physics.py`` (a ``git pull`` in an editable install, a local change) the integrator's cache
would still hold the old physics: a model that silently is not the one in the sources.

So before the first compiled function loads, :func:`ensure_consistent` hashes the sources of
every compiled module (:data:`COMPILED_MODULES`, checked against the package by a test) and
compares the digest with the one stored beside the cache; when they differ, the package's
cache files are removed and everything compiles afresh once. Where the package folder is
not writable (a system-wide install, whose sources change only by reinstalling, which
renews every file), nothing is stored or removed. A cache moved elsewhere with
``NUMBA_CACHE_DIR`` is not looked after.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Sequence
from pathlib import Path

__all__ = ["COMPILED_MODULES", "ensure_consistent", "sources_digest"]

#: Every module (relative to the package) with functions that numba caches on disk.
COMPILED_MODULES = (
    "linalg.py",
    "linear/kernels.py",
    "metrics_batch.py",
    "model/accumulator.py",
    "model/control_laws.py",
    "model/hardware.py",
    "model/hardware_jacobian.py",
    "model/jacobian.py",
    "model/layout.py",
    "model/rhs.py",
    "model/steady.py",
    "physics.py",
    "solver/domain.py",
    "solver/problems.py",
    "solver/rodas.py",
    "solver/rodas5.py",
    "solver/rosw.py",
    "solver/tsit5.py",
)

_PACKAGE = Path(__file__).resolve().parent
_STAMP = "compiled-sources.sha256"
_checked: set[Path] = set()


def sources_digest(root: Path, modules: Sequence[str]) -> str:
    """SHA-256 over the names and contents of ``modules`` under ``root`` (a missing file counts as empty).

    Parameters
    ----------
    root : Path
        Package folder.
    modules : sequence of str
        Source files relative to ``root``.

    Returns
    -------
    str
        Hex digest.
    """
    h = hashlib.sha256()
    for rel in modules:
        h.update(rel.encode() + b"\0")
        try:
            h.update((root / rel).read_bytes())
        except OSError:
            pass
        h.update(b"\0")
    return h.hexdigest()


def ensure_consistent(root: Path = _PACKAGE, modules: Sequence[str] = COMPILED_MODULES) -> bool:
    """Remove numba's cache files under ``root`` if the compiled sources changed since they were written.

    Runs once per process and folder; cheap (a hash of the sources, about a millisecond).

    Parameters
    ----------
    root : Path
        Package folder; its ``__pycache__`` folders hold the cache (``*.nbi``, ``*.nbc``).
    modules : sequence of str
        The compiled sources, relative to ``root``.

    Returns
    -------
    bool
        True if cache files were removed.
    """
    root = Path(root)
    if root in _checked:
        return False
    _checked.add(root)
    digest = sources_digest(root, modules)
    stamp = root / "__pycache__" / _STAMP
    try:
        if stamp.read_text(encoding="ascii").strip() == digest:
            return False
    except OSError:  # no stamp yet: a fresh install, or a cache written before this check existed
        pass
    if not os.access(root, os.W_OK):
        return False
    removed = False
    kept = False
    for pattern in ("*.nbi", "*.nbc"):
        for f in root.rglob(f"__pycache__/{pattern}"):
            try:
                f.unlink()
                removed = True
            except FileNotFoundError:  # another process removed it first
                pass
            except OSError:  # not ours to remove: it may be stale, so the sources are not recorded as cached
                kept = True
    if kept:
        return removed
    try:
        stamp.parent.mkdir(exist_ok=True)
        tmp = stamp.with_name(f"{_STAMP}.{os.getpid()}.tmp")
        tmp.write_text(digest + "\n", encoding="ascii")
        os.replace(tmp, stamp)
    except OSError:  # cannot record it: the next process checks again
        pass
    return removed
