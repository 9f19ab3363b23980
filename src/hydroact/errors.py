"""The errors hydroact raises on purpose, in one module that every layer may import.

Two families, told apart by what the user should do:

- :class:`UserError` -- the input is wrong (a bad file, key, unit, value or option).
  Its message is one line that names the key (or file) and the problem; the command
  line prints it as ``error: ...`` and exits with status 2, without a traceback.
  :class:`UnitError`, :class:`ParameterError`, :class:`ConfigError` and
  :class:`SweepError` are the specific kinds.
- :class:`RunError` -- the input was accepted but a run failed: the integrator
  (:class:`SimulationError`, with the time and state where it stopped) or the
  initial steady state (:class:`SteadyStateError`). The command line reports it
  the same way; studies record it per point.

This module imports nothing from hydroact, so that it never takes part in an import circle.
"""

from __future__ import annotations

__all__ = [
    "HydroactError", "UserError", "UnitError", "ParameterError", "ConfigError", "SweepError",
    "RunError", "SimulationError", "SteadyStateError", "shorten",
]

#: Longest echo of a user's value inside an error message [characters].
MAX_ECHO = 60


def shorten(text: object, limit: int = MAX_ECHO) -> str:
    """``repr``-like text of a user's value, cut in the middle when longer than ``limit`` characters.

    Parameters
    ----------
    text : object
        The value (its ``str`` is shown).
    limit : int
        Longest result [characters].

    Returns
    -------
    str
        The text, or its start and end around ``...(N characters)...``.

    Examples
    --------
    >>> shorten("1" * 100, 30)
    '11111111...(100 characters)...11111111'
    """
    s = str(text)
    if len(s) <= limit:
        return s
    note = f"...({len(s)} characters)..."
    keep = max(limit - len(note), 2) // 2
    return s[:keep] + note + s[-keep:]


class HydroactError(Exception):
    """Base of every error hydroact raises on purpose."""


class UserError(HydroactError, ValueError):
    """The user's input is wrong: reported in one line (``error: ...``), exit status 2."""


class _KeyedError(UserError):
    """A :class:`UserError` about one named field; ``key`` names it, ``message`` says what is wrong."""

    def __init__(self, key: str, message: str, others: tuple[str, ...] = ()) -> None:
        super().__init__(f"{key}: {message}")
        self.key = key
        self.message = message
        self.others = tuple(others)  # further fields the problem involves (a pair that conflicts)

    def __reduce__(self) -> tuple[type, tuple[str, str, tuple[str, ...]]]:  # picklable (Dask workers)
        return type(self), (self.key, self.message, self.others)


class UnitError(_KeyedError):
    """A value could not be converted to its field's SI unit; ``key`` names the field."""


class ParameterError(_KeyedError):
    """A parameter value is not physical; ``key`` names the offending field."""


class ConfigError(UserError):
    """A configuration is invalid; the message is one line naming the key (and file).

    A problem with an override names its key as the caller wrote it (``load.mas: unknown key``);
    ``command_line`` then holds the same message as the command line words it (``--set load.mas: ...``),
    and is None otherwise.
    """

    def __init__(self, message: str, command_line: str | None = None) -> None:
        super().__init__(message)
        self.command_line = command_line


class SweepError(UserError):
    """A sweep is misconfigured; the message is one line."""


class RunError(HydroactError, RuntimeError):
    """A run of accepted input failed (integrator or steady state)."""


class SteadyStateError(RunError):
    """The initial steady state could not be found."""


class SimulationError(RunError):
    """The integrator failed; carries the time and named state where it stopped."""

    def __init__(self, reason: str, t: float, state: dict[str, float]) -> None:
        worst = ", ".join(f"{k}={v:.6g}" for k, v in list(state.items())[:8])
        super().__init__(f"simulation failed at t = {t:.6g} s: {reason} (state: {worst})")
        self.reason = reason
        self.t = t
        self.state = state

    def __reduce__(self) -> tuple[type, tuple[str, float, dict[str, float]]]:
        return type(self), (self.reason, self.t, self.state)
