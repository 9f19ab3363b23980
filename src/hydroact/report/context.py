"""What every section of the report reads and adds to: the configuration, the output folder, files, numbers."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .claims import Claims

if TYPE_CHECKING:
    from ..actuator import Actuator
    from ..config import Config
    from ..experiments import Disturbance, SquareWave, Step

__all__ = ["PaperContext"]


@dataclass
class PaperContext:
    """The run of one report, shared by its sections (in the order of the assembler).

    Parameters
    ----------
    config : Config
        The resolved configuration.
    out : Path
        The output folder (exists).
    quick : bool
        Coarser grids (same figures and tables, fewer points).
    say : callable
        Progress messages.
    files : list of Path
        Every file written so far (a section appends what it writes).
    numbers : dict
        The report's key numbers, by section (returned in :class:`~hydroact.report.PaperReport`).
    parts : dict
        What a section leaves for later ones, by section name (e.g. the compliance curve for
        the design example and the Pareto front).
    claims : Claims
        Every sentence that states a comparison, a trend or a cause, with its data and predicate
        (written to ``claims.json`` / ``claims.csv``).
    """

    config: Config
    out: Path
    quick: bool
    say: Callable[[str], None]
    files: list[Path] = field(default_factory=list)
    numbers: dict[str, Any] = field(default_factory=dict)
    parts: dict[str, Any] = field(default_factory=dict)
    claims: Claims = field(default_factory=Claims)

    def claim(self, *candidates: Any) -> str:
        """:meth:`Claims.say <hydroact.report.claims.Claims.say>` on this report's claims, escaped for HTML.

        Parameters
        ----------
        *candidates : Claim
            The wordings offered for one sentence.

        Returns
        -------
        str
            HTML text ("" when no wording holds).
        """
        from .html import esc

        return esc(self.claims.say(*candidates))

    @property
    def actuator(self) -> Actuator:
        """The configuration's actuator."""
        return self.config.actuator

    @property
    def step(self) -> Step:
        """The configuration's step experiment."""
        return self.config.experiment("step")

    @property
    def disturbance(self) -> Disturbance:
        """The configuration's disturbance experiment."""
        return self.config.experiment("disturbance")

    @property
    def square(self) -> SquareWave:
        """The configuration's square-wave experiment."""
        return self.config.experiment("square")

    def with_accumulators(self) -> tuple[Actuator, str]:
        """The actuator with accumulators (its own, or 2e5 N/m springs if it has none) and a note saying which.

        Returns
        -------
        actuator : Actuator
            The actuator with accumulators.
        note : str
            Which accumulators these are.
        """
        from ..studies.compliance import with_stiffness

        act = self.actuator
        if act.accumulator_1 is None and act.accumulator_2 is None:
            return with_stiffness(act, 2e5), "default accumulators (the preset has none; 2e5 N/m springs)"
        return act, "the preset's own accumulators"

    def written(self, path: Path) -> Path:
        """Record that ``path`` was written; returns it.

        Parameters
        ----------
        path : Path
            A file in the output folder.

        Returns
        -------
        Path
            ``path``.
        """
        self.files.append(path)
        return path
