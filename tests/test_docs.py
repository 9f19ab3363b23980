"""The API reference builds from the docstrings (pdoc), and importing hydroact stays light."""

from __future__ import annotations

import re
import subprocess
import sys
import warnings
from pathlib import Path

import pytest


def test_api_reference_builds(tmp_path: Path) -> None:
    pdoc = pytest.importorskip("pdoc")

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # pdoc warns about what it cannot resolve; the build must still finish
        pdoc.render.configure(docformat="numpy")
        pdoc.pdoc("hydroact", "hydroact.simulate", "hydroact.config", "hydroact.errors", "hydroact.metrics",
                  "hydroact.physics", "hydroact.studies", output_directory=tmp_path)
    index = (tmp_path / "hydroact.html").read_text(encoding="utf-8")
    assert "simulate" in index and "load_config" in index
    page = (tmp_path / "hydroact" / "simulate.html").read_text(encoding="utf-8")
    assert "Rodas4" in page and "max_steps" in page


def test_import_hydroact_loads_no_heavy_library() -> None:
    code = ("import sys, hydroact, hydroact.cli; hydroact.cli.build_parser(); "
            "print(sorted(m for m in ('matplotlib', 'pandas', 'dask', 'pint', 'numba', 'scipy') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]", out


def test_every_image_the_docs_show_is_in_the_repository() -> None:
    """Each ![..](path) in README.md and docs/*.md names a file that is tracked next to it."""
    root = Path(__file__).resolve().parents[1]
    pages = [root / "README.md", *sorted((root / "docs").glob("*.md"))]
    missing = []
    for page in pages:
        for target in re.findall(r"!\[[^\]]*\]\(([^)\s]+)\)", page.read_text(encoding="utf-8")):
            if "://" not in target and not (page.parent / target).is_file():
                missing.append(f"{page.relative_to(root)}: {target}")
    assert not missing, missing
