"""Shared test configuration.

Hypothesis: the ``ci`` profile (loaded when ``HYPOTHESIS_PROFILE=ci`` or ``CI`` is set, as
``.ci/run`` does) derandomises the search, so a CI run is reproducible and a failure there
is the same failure on a developer's machine; the default ``dev`` profile keeps the random
search (it finds new counterexamples) and prints the seed of a failure.

The suite runs numba's JIT, the reference: a user's ahead-of-time core is not used, and no
cold command builds one (``HYDROACT_NO_AOT``, inherited by the subprocesses);
tests/test_aot.py turns the core on where it tests it.
"""

from __future__ import annotations

import os
import signal
from collections.abc import Callable, Iterator

import pytest
from hypothesis import HealthCheck, settings

os.environ["HYDROACT_NO_AOT"] = "1"

settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("dev", deadline=None, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci" if os.environ.get("CI") else "dev"))


@pytest.fixture(scope="session")
def compiled() -> None:
    """Load (or compile, about a minute on a cold cache) the solver before any alarm is set."""
    import hydroact as h

    h.simulate(h.Actuator(), h.Step(duration=2e-3, sample_time=1e-3))


@pytest.fixture()
def no_hang(compiled: None) -> Iterator[None]:
    """An alarm that turns a hang into a failure (not a timing assertion: answers take seconds)."""
    def hung(signum: int, frame: object) -> None:
        raise TimeoutError("no answer within 120 s")

    old = signal.signal(signal.SIGALRM, hung)
    signal.alarm(120)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, old)


@pytest.fixture()
def cli(capsys: pytest.CaptureFixture[str]) -> Callable[[list[str]], tuple[int, str, str]]:
    """``cli(args)`` runs the command line in-process: ``(exit status, stdout, stderr)``."""
    from hydroact.cli import main

    def run(args: list[str]) -> tuple[int, str, str]:
        try:
            code = main(args)
        except SystemExit as exc:
            code = int(exc.code or 0)
        out, err = capsys.readouterr()
        return code, out, err

    return run


# --- quick paper reports, rendered once per session and shared by the report tests -------------------------------
#: name -> (configuration, --set overrides): both presets, the README's example and swept extremes that push the
#: report's sentences into their other branches.
REPORT_CASES = {
    "default": ("default", ()),
    "robot_joint": ("robot_joint", ()),
    "my_joint": ("examples/my_joint.toml", ()),
    "unstable_gain": ("default", ("controller.kp=900 1/m",)),  # beyond the fixed spool's stability boundary
    "limit_cycle": ("tests/data/limit_cycling_joint.toml", ()),  # oscillates for ever with and without accumulators
    "inertial_load": ("default", ("load.stiffness=0 N/m",)),
    "independent_area": ("default", ("controller.type=independent_area",)),
    "unequal_supplies": ("default", ("supply.supply_pressure_2=9 MPa",)),
    "stiff": ("default", ("accumulators.stiffness=5e7 N/m",)),
    "opposing_load": ("default", ("piston.external_force=-3 kN",)),
}


@pytest.fixture(scope="session")
def paper_report(tmp_path_factory: pytest.TempPathFactory):
    """``render(name) -> report.html path``: the quick report of ``REPORT_CASES[name]``, rendered on first use."""
    from pathlib import Path

    from hydroact.report import run_paper

    root = Path(__file__).resolve().parent.parent
    done: dict[str, Path] = {}

    def render(name: str) -> Path:
        if name not in done:
            source, overrides = REPORT_CASES[name]
            if source.endswith(".toml"):
                source = str(root / source)
            done[name] = run_paper(tmp_path_factory.mktemp(name), source, quick=True, overrides=overrides).report
        return done[name]

    return render


def visible_text(report) -> str:
    """A report's visible text: images, styles and tags removed, entities decoded, whitespace collapsed."""
    import html
    import re

    raw = report.read_text(encoding="utf-8")
    raw = re.sub(r"<style>.*?</style>", " ", raw, flags=re.S)
    raw = re.sub(r'src="data:image/png;base64,[^"]*"', "", raw)
    raw = re.sub(r"<[^>]+>", " ", raw)
    return re.sub(r"\s+", " ", html.unescape(raw))


@pytest.fixture(scope="session")
def page_text():
    """``page_text(path) -> str``: the visible text of a report.html."""
    return visible_text


@pytest.fixture(scope="session")
def report_cases() -> dict[str, tuple[str, tuple[str, ...]]]:
    """The report cases: name -> (configuration, overrides)."""
    return REPORT_CASES


def pytest_generate_tests(metafunc: pytest.Metafunc) -> None:
    """A test that takes ``report_case`` runs once per case of ``REPORT_CASES``."""
    if "report_case" in metafunc.fixturenames:
        metafunc.parametrize("report_case", list(REPORT_CASES), scope="session")
