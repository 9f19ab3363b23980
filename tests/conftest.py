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
