"""One standard figure of a simulation: position, pressures, valve areas, forces."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from .signals import Signals

__all__ = ["plot_result"]


def plot_result(result: "Signals", path: str | Path | None = None, dpi: int = 130) -> "Figure":
    """Four stacked panels over time [ms]: position, chamber pressures, valve areas, forces.

    Parameters
    ----------
    result : Result
        A simulation result.
    path : str or Path, optional
        Write the figure there as PNG (``dpi`` dots per inch).
    dpi : int
        Resolution of the written file.

    Returns
    -------
    matplotlib.figure.Figure
        The figure (never shown; close it with ``matplotlib.pyplot.close`` when done).
    """
    # The object-oriented API with an explicit Agg canvas: no GUI backend, no global state.
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    act = result.actuator
    exp = result.experiment
    t = result.t * 1e3
    fig = Figure(figsize=(10.0, 9.5))
    FigureCanvasAgg(fig)
    axes = fig.subplots(4, 1, sharex=True)

    ax = axes[0]
    ax.plot(t, result["x_command"] * 1e3, color="0.45", ls="--", lw=1.2, label="command $x_d$")
    ax.plot(t, result["x"] * 1e3, color="C0", lw=1.6, label="position $x$")
    ax.set_ylabel("position [mm]")
    ax.set_title("Piston position and command")

    ax = axes[1]
    s = act.supply
    ax.plot(t, result["p1"] * 1e-6, color="C3", lw=1.4, label="$p_1$ (chamber 1)")
    ax.plot(t, result["p2"] * 1e-6, color="C2", lw=1.4, label="$p_2$ (chamber 2)")
    levels: dict[float, str] = {}
    for val, lab in ((s.supply_pressure_1, "supply"), (s.supply_pressure_2, "supply 2"),
                     (s.return_pressure_1, "return"), (s.return_pressure_2, "return 2")):
        levels.setdefault(val, lab.replace(" 2", ""))
    for val, lab in levels.items():
        ax.axhline(val * 1e-6, color="0.5", ls=":" if "return" in lab else "-.", lw=1.0,
                   label=f"{lab} {val * 1e-6:.3g} MPa")
    ax.set_ylabel("pressure [MPa]")
    ax.set_title("Chamber pressures (absolute) with supply and return levels")

    ax = axes[2]
    # Four distinct dash patterns and markers, thick lines under thin ones, so that edges with equal
    # areas (a spool opens s1 and r2 together) stay visible on top of each other.
    every = max(1, t.size // 12)
    for name, color, ls, lw, mk, label in (
            ("area_s1", "C3", "-", 3.0, None, "supply→1 (s1)"),
            ("area_r1", "C1", (0, (6, 3)), 2.0, "s", "1→return (r1)"),
            ("area_s2", "C2", "-.", 2.2, None, "supply→2 (s2)"),
            ("area_r2", "C0", (0, (1.5, 1.5)), 1.4, "o", "2→return (r2)")):
        ax.plot(t, result[name] * 1e6, color=color, ls=ls, lw=lw, marker=mk, markevery=(every // 2, every),
                ms=4, mfc="none", label=label)
    ax.set_ylabel("open area [mm$^2$]")
    ax.set_title("Valve areas")

    ax = axes[3]
    ax.plot(t, result["force_actuator"], color="C4", lw=1.4, label="actuator (hydraulic) force")
    ax.plot(t, result["force_load"], color="C5", lw=1.2, ls="--", label="force on the load")
    ax.set_ylabel("force [N]")
    ax.set_title("Forces")
    ax.set_xlabel("time [ms]")

    for ax in axes:
        ax.grid(True, alpha=0.3)
        # legends beside the panels, never over the transient
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, framealpha=0.85, borderaxespad=0.0)
        ax.set_xlim(t[0], t[-1])
    fig.suptitle(f"{act.name}: {exp.name} experiment", fontsize=13, fontweight="bold")
    fig.tight_layout()
    if path is not None:
        fig.savefig(str(path), dpi=dpi, format="png")
    return fig

