"""The output folder of a sweep: ``meta.json``, ``parts/chunk-NNNNN.parquet``, final tables.

Layout::

    DIR/meta.json                    what was swept: version, resolved configuration,
                                     specs, every point, experiments, chunks
    DIR/parts/chunk-00042.parquet    the metrics of one chunk, written when it finishes
    DIR/results.parquet              all points sorted by point number (when complete)
    DIR/results.csv                  the same as CSV

Every file is written to a temporary name in its folder and renamed into place
(:func:`os.replace`), so a part file that exists is complete; leftovers of an
interrupted write (``.*.tmp``) are removed on resume.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Callable, Iterable

import numpy as np
import pandas as pd

__all__ = ["META", "PARTS", "part_path", "write_atomic", "write_meta", "read_meta", "write_part",
           "completed_chunks", "clean_temporaries", "assemble_results"]

META = "meta.json"
PARTS = "parts"
RESULTS = "results"


def part_path(out: Path, chunk_id: int) -> Path:
    return out / PARTS / f"chunk-{chunk_id:05d}.parquet"


def write_atomic(path: Path, write: Callable[[Path], None]) -> None:
    """Write ``path`` via a temporary file in the same folder and an atomic rename."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        write(tmp)
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_meta(out: Path, meta: dict[str, Any]) -> None:
    text = json.dumps(meta, indent=1, allow_nan=False) + "\n"
    write_atomic(out / META, lambda p: p.write_text(text, encoding="utf-8"))


def read_meta(out: Path) -> dict[str, Any]:
    with open(out / META, encoding="utf-8") as fh:
        return json.load(fh)  # type: ignore[no-any-return]


def write_part(out: Path, chunk_id: int, df: pd.DataFrame) -> None:
    write_atomic(part_path(out, chunk_id), lambda p: df.to_parquet(p, index=False))


def clean_temporaries(out: Path) -> int:
    """Remove leftovers of interrupted writes; returns how many."""
    n = 0
    for folder in (out, out / PARTS):
        if folder.is_dir():
            for p in folder.glob(".*.tmp"):
                p.unlink(missing_ok=True)
                n += 1
    return n


def completed_chunks(out: Path, chunks: list[list[int]]) -> set[int]:
    """Chunks whose part file exists and holds exactly the chunk's points.

    A part file that does not match (unreadable, other points) is removed, so the
    chunk is computed again.
    """
    import pyarrow.parquet as pq

    done: set[int] = set()
    for cid, idx in enumerate(chunks):
        p = part_path(out, cid)
        if not p.exists():
            continue
        try:
            points = pq.read_table(p, columns=["point"]).column("point").to_numpy()
            ok = np.array_equal(np.sort(points), np.asarray(sorted(idx)))
        except Exception:
            ok = False
        if ok:
            done.add(cid)
        else:
            p.unlink()
    return done


def assemble_results(out: Path, n_chunks: int, keys: Iterable[str], n_points: int,
                     experiments: Iterable[str]) -> pd.DataFrame:
    """Concatenate the parts, sort by point, check every point is there exactly once, write the tables."""
    frames = [pd.read_parquet(part_path(out, cid)) for cid in range(n_chunks)]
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
    write_atomic(out / f"{RESULTS}.parquet", lambda p: df.to_parquet(p, index=False))
    write_atomic(out / f"{RESULTS}.csv", lambda p: df.to_csv(p, index=False))
    return df
