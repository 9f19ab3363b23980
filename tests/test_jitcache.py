"""numba's cache is dropped when any compiled source changed, not only the function's own file."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from hydroact import jitcache

MODULES = ("a.py", "sub/b.py")


def _package(tmp_path: Path) -> Path:
    root = tmp_path / "pkg"
    (root / "sub").mkdir(parents=True)
    (root / "a.py").write_text("A = 1\n")
    (root / "sub" / "b.py").write_text("B = 2\n")
    return root


def _caches(root: Path) -> list[Path]:
    files = [root / "__pycache__" / "a.f-3.py311.nbi", root / "__pycache__" / "a.f-3.py311.1.nbc",
             root / "sub" / "__pycache__" / "b.g-7.py311.nbi"]
    for f in files:
        f.parent.mkdir(exist_ok=True)
        f.write_bytes(b"cache")
    return files


def _check(root: Path) -> bool:
    jitcache._checked.discard(root)  # a new process
    return jitcache.ensure_consistent(root, MODULES)


def test_a_change_in_any_compiled_source_drops_every_cache_file(tmp_path: Path) -> None:
    root = _package(tmp_path)
    files = _caches(root)
    assert _check(root)  # no record of the sources the cache came from: dropped
    assert not any(f.exists() for f in files)
    files = _caches(root)
    assert not _check(root)  # same sources: the cache stays
    assert all(f.exists() for f in files)
    (root / "sub" / "b.py").write_text("B = 3\n")  # the callee's file, not the caller's
    assert _check(root)
    assert not any(f.exists() for f in files)
    assert (root / "a.py").read_text() == "A = 1\n"  # sources untouched
    files = _caches(root)
    assert not _check(root)
    assert all(f.exists() for f in files)


def test_once_per_process_and_nothing_removed_where_it_cannot_write(tmp_path: Path,
                                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    root = _package(tmp_path)
    _check(root)
    files = _caches(root)
    (root / "a.py").write_text("A = 5\n")
    assert not jitcache.ensure_consistent(root, MODULES)  # already checked in this process
    monkeypatch.setattr(jitcache.os, "access", lambda *a: False)
    assert not _check(root)
    assert all(f.exists() for f in files)


def test_every_compiled_module_of_the_package_is_watched() -> None:
    pkg = Path(jitcache.__file__).parent
    compiled = {p.relative_to(pkg).as_posix() for p in pkg.rglob("*.py")
                if re.search(r"^@(njit|jit|vectorize|guvectorize)\b", p.read_text(encoding="utf-8"), re.M)}
    # the layout's integer constants are folded into the compiled code, so they count too
    compiled.add("model/layout.py")
    assert compiled == set(jitcache.COMPILED_MODULES)
    digest = jitcache.sources_digest(pkg, jitcache.COMPILED_MODULES)
    assert digest == jitcache.sources_digest(pkg, jitcache.COMPILED_MODULES) and len(digest) == 64


def test_sources_are_not_recorded_while_a_stale_cache_file_could_not_be_removed(tmp_path: Path,
                                                                               monkeypatch: pytest.MonkeyPatch) -> None:
    root = _package(tmp_path)
    files = _caches(root)
    real_unlink = Path.unlink

    def refuse(self: Path, missing_ok: bool = False) -> None:
        if self.name.endswith(".nbc"):
            raise PermissionError(13, "Permission denied", str(self))
        real_unlink(self, missing_ok=missing_ok)

    monkeypatch.setattr(Path, "unlink", refuse)
    _check(root)
    assert files[1].exists() and not (root / "__pycache__" / jitcache._STAMP).exists()
    monkeypatch.setattr(Path, "unlink", real_unlink)
    assert _check(root)  # the next process tries again, and records the sources once it could
    assert not any(f.exists() for f in files) and (root / "__pycache__" / jitcache._STAMP).exists()
