"""Shared test configuration.

Hypothesis: the ``ci`` profile (loaded when ``HYPOTHESIS_PROFILE=ci`` or ``CI`` is set, as
``.ci/run`` does) derandomises the search, so a CI run is reproducible and a failure there
is the same failure on a developer's machine; the default ``dev`` profile keeps the random
search (it finds new counterexamples) and prints the seed of a failure.
"""

from __future__ import annotations

import os

from hypothesis import HealthCheck, settings

settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("dev", deadline=None, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci" if os.environ.get("CI") else "dev"))
