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

from hypothesis import HealthCheck, settings

os.environ["HYDROACT_NO_AOT"] = "1"

settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("dev", deadline=None, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci" if os.environ.get("CI") else "dev"))
