"""Choices and defaults shared by the sweep engine and its command line (imports nothing)."""

from __future__ import annotations

__all__ = ["EXPERIMENT_CHOICES", "DEFAULT_CHUNK_SIZE", "SAMPLING_METHODS", "MAX_POINTS"]

#: Experiments a sweep can run ("both" = step and disturbance).
EXPERIMENT_CHOICES = ("step", "disturbance", "both")
#: Points per chunk unless the user chooses.
DEFAULT_CHUNK_SIZE = 128
#: How distributions are sampled: Latin hypercube or independent draws.
SAMPLING_METHODS = ("lhs", "random")
#: Default cap on the points of one sweep (``max_points`` / ``--max-points`` raise it): the plan
#: holds every point in memory and in ``meta.json`` (a million points of two keys: about 0.8 GiB
#: while planning, a 65 MB ``meta.json``).
MAX_POINTS = 1_000_000
