"""The output folder of a sweep: ``meta.json``, checksummed ``parts/``, final tables, a lock.

Layout::

    DIR/meta.json                    what was swept: version, resolved configuration,
                                     specs, every point, experiments, chunks
    DIR/parts/chunk-00042.parquet    the metrics of one chunk, written when it finishes
    DIR/parts/chunk-00042.sha256     its SHA-256 (``sha256sum -c`` format)
    DIR/results.parquet              all points sorted by point number (when complete)
    DIR/results.csv                  the same as CSV
    DIR/.lock                        locked (``flock``) while a sweep runs in DIR

Every file is written to a temporary name in its folder and renamed into place
(:func:`os.replace`), so a file that exists is complete; leftovers of an interrupted
write (``.*.tmp``) are removed on resume. A part counts as done only if its checksum
file exists and matches its content and it holds exactly the chunk's points; any
other part is removed and computed again. The two final tables are both written to
temporaries first and renamed only when both are complete, so there is either both
or neither. The lock is released by the operating system when its process ends,
however it ends, so a killed sweep never leaves a stale lock.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator

import numpy as np
import pandas as pd

from ..errors import SweepError

__all__ = ["META", "PARTS", "LOCK", "StoreError", "part_path", "checksum_path", "write_atomic", "write_meta",
           "read_meta", "write_part", "completed_chunks", "clean_temporaries", "is_blank", "lock",
           "assemble_results"]

META = "meta.json"
PARTS = "parts"
RESULTS = "results"
LOCK = ".lock"


class StoreError(SweepError):
    """A file of the sweep folder cannot be written or read back intact; the message names it."""


def part_path(out: Path, chunk_id: int) -> Path:
    return out / PARTS / f"chunk-{chunk_id:05d}.parquet"


def checksum_path(out: Path, chunk_id: int) -> Path:
    return out / PARTS / f"chunk-{chunk_id:05d}.sha256"


def _tmp(path: Path) -> Path:
    return path.with_name(f".{path.name}.{os.getpid()}.tmp")


def _failed(path: Path, exc: OSError, what: str) -> StoreError:
    return StoreError(f"cannot write {path}: {exc.strerror or exc}; {what}")


def _write_tmp(path: Path, write: Callable[[Path], None]) -> Path:
    """Write and fsync the temporary of ``path``; on failure remove it and re-raise."""
    tmp = _tmp(path)
    try:
        write(tmp)
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return tmp


def write_atomic(path: Path, write: Callable[[Path], None]) -> None:
    """Write ``path`` via a temporary file in the same folder and an atomic rename (OSError on failure)."""
    tmp = _write_tmp(path, write)
    try:
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_meta(out: Path, meta: dict[str, Any]) -> None:
    text = json.dumps(meta, indent=1, allow_nan=False) + "\n"
    try:
        write_atomic(out / META, lambda p: p.write_text(text, encoding="utf-8"))
    except OSError as exc:
        raise _failed(out / META, exc, "nothing was computed yet") from None


def read_meta(out: Path) -> dict[str, Any]:
    with open(out / META, encoding="utf-8") as fh:
        return json.load(fh)  # type: ignore[no-any-return]


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def write_part(out: Path, chunk_id: int, df: pd.DataFrame) -> None:
    """Store one chunk's table and then its checksum (a part without a checksum is not done)."""
    path = part_path(out, chunk_id)
    buf = io.BytesIO()
    df.to_parquet(buf, index=False)
    data = buf.getvalue()
    line = f"{_sha256(data)}  {path.name}\n"
    try:
        write_atomic(path, lambda p: p.write_bytes(data))
        write_atomic(checksum_path(out, chunk_id), lambda p: p.write_text(line, encoding="ascii"))
    except OSError as exc:
        raise _failed(path, exc, f"the chunks finished before are stored in {out}/{PARTS}; "
                                 f"free the space and run the same command with --resume") from None


def _read_part(out: Path, chunk_id: int) -> pd.DataFrame | None:
    """The part's table if its checksum matches, else None (missing, changed or unreadable)."""
    import pyarrow.parquet as pq

    try:
        data = part_path(out, chunk_id).read_bytes()
        expected = checksum_path(out, chunk_id).read_text(encoding="ascii").split()[0]
    except (OSError, ValueError, IndexError):
        return None
    if _sha256(data) != expected:
        return None
    try:
        return pq.read_table(io.BytesIO(data)).to_pandas()
    except Exception:  # a checksum over a file that never was a table
        return None


def clean_temporaries(out: Path) -> int:
    """Remove leftovers of interrupted writes; returns how many."""
    n = 0
    for folder in (out, out / PARTS):
        if folder.is_dir():
            for p in folder.glob(".*.tmp"):
                p.unlink(missing_ok=True)
                n += 1
    return n


def is_blank(out: Path) -> bool:
    """True if ``out`` holds nothing of a sweep yet: missing, empty, or only an empty ``parts/``.

    The lock file and temporaries do not count (a sweep killed during start-up leaves those).
    """
    if not out.is_dir():
        return not out.exists()
    for p in out.iterdir():
        if p.name == LOCK or (p.name.startswith(".") and p.name.endswith(".tmp")):
            continue
        if p.name == PARTS and p.is_dir() and all(q.name.endswith(".tmp") for q in p.iterdir()):
            continue
        return False
    return True


def completed_chunks(out: Path, chunks: list[list[int]]) -> tuple[set[int], list[int]]:
    """Chunks whose part file is intact (checksum) and holds exactly the chunk's points.

    Returns ``(done, rejected)``: ``rejected`` lists the chunks whose part file
    existed but failed a check; those files are removed, so the chunks are computed again.
    """
    done: set[int] = set()
    rejected: list[int] = []
    for cid, idx in enumerate(chunks):
        p = part_path(out, cid)
        if not p.exists():
            checksum_path(out, cid).unlink(missing_ok=True)
            continue
        df = _read_part(out, cid)
        ok = df is not None and "point" in df and np.array_equal(np.sort(df["point"].to_numpy()),
                                                                 np.asarray(sorted(idx)))
        if ok:
            done.add(cid)
        else:
            rejected.append(cid)
            p.unlink()
            checksum_path(out, cid).unlink(missing_ok=True)
    return done, rejected


@contextlib.contextmanager
def lock(out: Path) -> Iterator[None]:
    """Hold ``out/.lock`` exclusively, or raise :class:`StoreError` naming the process that holds it."""
    try:
        import fcntl
    except ImportError:  # no flock on this platform: run unlocked
        yield
        return
    path = out / LOCK
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as exc:
        raise StoreError(f"cannot write in {out}: {exc.strerror or exc}") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode("ascii", "replace").strip() or "unknown"
            raise StoreError(f"--out {str(out)!r} is in use by another sweep (process {holder}); wait for it "
                             f"to finish or choose another folder") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode("ascii"), 0)
        yield
    finally:
        os.close(fd)  # releases the lock


def assemble_results(out: Path, n_chunks: int, keys: Iterable[str], n_points: int,
                     experiments: Iterable[str]) -> pd.DataFrame:
    """Concatenate the verified parts, sort by point, check every point is there once, write the tables."""
    frames = []
    for cid in range(n_chunks):
        df = _read_part(out, cid)
        if df is None:
            raise StoreError(f"{part_path(out, cid)} is missing or changed since it was written (checksum); "
                             f"run the same command with --resume to compute it again")
        frames.append(df)
    df = pd.concat(frames, ignore_index=True, sort=False) if frames else pd.DataFrame()
    points = df["point"].to_numpy()
    if len(points) != n_points or not np.array_equal(np.sort(points), np.arange(n_points)):
        missing = np.setdiff1d(np.arange(n_points), points).size
        dup = len(points) - np.unique(points).size
        raise RuntimeError(f"{out}: the parts hold {len(points)} rows for {n_points} points "
                           f"({missing} missing, {dup} duplicated)")
    head = ["point", *keys, "status", "reason"]
    metric_cols = [c for c in df.columns if c not in head]
    rank = {name: i for i, name in enumerate(experiments)}
    first_seen = {c: i for i, c in enumerate(metric_cols)}
    metric_cols.sort(key=lambda c: (rank.get(c.split(".", 1)[0], len(rank)), first_seen[c]))
    df = df[head + metric_cols].sort_values("point", kind="stable").reset_index(drop=True)
    df["point"] = df["point"].astype(np.int64)
    _write_finals(out, df)
    return df


def _write_finals(out: Path, df: pd.DataFrame) -> None:
    """Both final tables or neither: write both temporaries, then rename both."""
    targets = [(out / f"{RESULTS}.parquet", lambda p: df.to_parquet(p, index=False)),
               (out / f"{RESULTS}.csv", lambda p: df.to_csv(p, index=False))]
    for path, _ in targets:  # a table from an earlier assembly must not outlive a failed one
        path.unlink(missing_ok=True)
    tmps: list[Path] = []
    what = ("neither results file was written; the parts are kept: free the space and run the same "
            "command with --resume")
    try:
        for path, write in targets:
            try:
                tmps.append(_write_tmp(path, write))
            except OSError as exc:
                raise _failed(path, exc, what) from None
        for (path, _), tmp in zip(targets, tmps):
            try:
                os.replace(tmp, path)
            except OSError as exc:
                for done, _ in targets:
                    done.unlink(missing_ok=True)
                raise _failed(path, exc, what) from None
    finally:
        for tmp in tmps:
            tmp.unlink(missing_ok=True)
