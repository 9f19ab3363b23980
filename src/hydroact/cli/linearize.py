"""The ``hydroact linearize`` command: the linear model about an operating point, its poles and responses."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from ..errors import UserError
from .common import (
    add_out_arguments,
    add_set_argument,
    add_source_arguments,
    announce_compilation,
    prepare_out,
    resolve_source,
)

__all__ = ["cmd_linearize", "linear_report", "register"]

_DESCRIPTION = """\
Linearise the actuator on its exact analytic Jacobian about the steady operating point
(the initial position, external force and supply pressures of the configuration; change
them with --set piston.initial_position=..., --set piston.external_force="2 kN"), or about
the state of a simulation at time T (--at-time, with --experiment). Prints the poles
(natural frequency, damping ratio, the part each mode moves), the hydraulic natural
frequency and damping omega_h / zeta_h of the plant, the valve coefficients Kq, Kc, Kp,
the closed-loop bandwidth at -3 dB and at -90 deg, gain and phase margins of the loop
broken at the valve command, and the static stiffness F_load / x; for an unstable loop
instead each unstable pole's growth rate, frequency and doubling time. The model holds no
regularisation slope: dry friction has none at rest (its effect is the "friction" line:
stable without friction, or stable only through friction up to an oscillation amplitude),
and a point where the answer would follow a regularisation width (the piston on an end
stop, an open orifice near zero drop, a chamber at the cavitation floor) is reported as
undetermined, as is one inside a band of the hardware (a relief valve at its cracking
pressure or in its hysteresis, a valve play or dead band the point sits in, a clipped
valve flow, a gas accumulator exactly at its precharge). The notes say what the model
holds of each part (a gas accumulator's stiffness, a line's quarter-wave frequency, ...).
--out DIR writes
bode.png, impedance.png, poles.csv, summary.json and the closed-loop and plant matrices
(matrices.npz; A.csv, B.csv, C.csv, D.csv for the closed loop, with named rows and columns).
"""


def register(sub: Any) -> None:
    """Register ``linearize`` on the sub-command parser ``sub``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The sub-commands of the ``hydroact`` parser.
    """
    p = sub.add_parser("linearize", help="linear model: poles, omega_h, bandwidth, margins, impedance",
                       description=_DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_source_arguments(p)
    p.add_argument("--at-time", default=None, metavar="T",
                   help="linearise about the state of the --experiment simulation at time T, e.g. '12 ms'")
    p.add_argument("--experiment", default="step", choices=("step", "disturbance", "square"),
                   help="the simulation for --at-time (default step)")
    add_set_argument(p)
    add_out_arguments(p, "bode.png, impedance.png, poles.csv, summary.json and the matrices")
    p.add_argument("--json", action="store_true", help="print the summary (SI units) as one JSON object, nothing else")
    p.set_defaults(func=cmd_linearize)


def _finite(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def friction_report(model: Any) -> dict[str, Any] | None:
    """The describing-function friction verdict of a model about an equilibrium (JSON-ready), else ``None``.

    Parameters
    ----------
    model : hydroact.linear.LinearModel
        A friction-free linear model.

    Returns
    -------
    dict or None
        :meth:`hydroact.linear.FrictionVerdict.to_json`; ``None`` away from an equilibrium
        (a point of a trajectory), or where the model gives no verdict.
    """
    from ..linear import friction_verdict

    op = model.point
    if model.undetermined or model.friction != "exclude" or (op.source != "steady state"
                                                             and op.equilibrium_residual > 1e-6):
        return None
    return friction_verdict(model).to_json()


def linear_report(model: Any) -> dict[str, Any]:
    """The JSON-ready summary of a linear model (SI units: rad/s, deg, N/m, m^2/s, ...).

    Parameters
    ----------
    model : hydroact.linear.LinearModel
        The linear model.

    Returns
    -------
    dict
        ``operating_point``, ``poles``, ``frequency`` (omega_h, zeta_h, bandwidths,
        margins, static stiffness), ``valve`` (Kq, Kc, Kp), ``stability`` (with the
        ``unstable_poles``: growth rate, frequency, doubling time), ``friction`` (the
        describing-function verdict, :func:`friction_report`), ``undetermined`` and
        ``notes``; non-finite values as ``null``. When the closed loop is unstable the
        loop's margins, bandwidths and static stiffness are ``null`` (they describe no
        usable response); when the model is undetermined so are the poles, the frequency
        results and the verdicts.
    """
    import numpy as np

    from ..linear import frequency_analysis, modes, valve_coefficients
    from ..linear.stability import unstable_poles
    from ..model.hardware import node_pressures

    op = model.point
    outs = op.outputs()
    rep: dict[str, Any] = {
        "operating_point": {"source": op.source, "x": float(op.state[0]), "p1": float(op.state[2]),
                            "p2": float(op.state[3]), "valve_command": outs["valve_command"],
                            "force_load": outs["force_load"]},
        "undetermined": list(model.undetermined), "notes": list(model.notes)}
    if model.undetermined:
        rep.update({"poles": None, "frequency": None, "valve": None, "friction": None,
                    "stability": {"stable": None, "max_real_part": None, "unstable_poles": None}})
        return rep
    fa = frequency_analysis(model)
    ps1, ps2, pr1, pr2, pv1, pv2 = node_pressures(op.state, op.params)  # where the valves work (a pump, lines, tank)
    vc = valve_coefficients(op.actuator, outs["valve_command"], pv1, pv2, nodes=(ps1, ps2, pr1, pr2))
    ev = np.linalg.eigvals(model.matrices("closed")[0])
    mr = float(np.max(ev.real))
    freq = {k: _finite(v) for k, v in fa.summary().items()}
    freq["static_stiffness_infinite"] = bool(math.isinf(fa.static_stiffness))  # integral action: JSON has no inf
    if not mr < 0.0:
        freq.update({k: None for k in freq if k not in ("omega_h", "zeta_h", "static_stiffness_infinite")})
        freq["static_stiffness_infinite"] = None
    rep.update({
        "poles": [{"real": m.eigenvalue.real, "imag": m.eigenvalue.imag, "natural_frequency": m.natural_frequency,
                   "damping_ratio": m.damping_ratio, "mode": m.label} for m in modes(model)],
        "frequency": freq,
        "valve": {"kq": vc.kq, "kc": vc.kc, "kp": _finite(vc.kp)},
        "stability": {"stable": bool(mr < 0.0), "max_real_part": mr, "unstable_poles": unstable_poles(ev)},
        "friction": friction_report(model),
    })
    return rep


def _verdict_lines(rep: dict[str, Any]) -> list[str]:
    """The closed-loop verdict: stable, or each unstable pole with its growth, frequency and doubling time."""
    hz = 1.0 / (2.0 * math.pi)
    st = rep["stability"]
    if st["stable"]:
        lines = [f"closed loop                          stable (largest real part {st['max_real_part']:.4g} 1/s)"]
    else:
        lines = [f"closed loop                          UNSTABLE (largest real part {st['max_real_part']:.4g} 1/s)"]
        for u in st["unstable_poles"]:
            kind = f"oscillating at {u['frequency'] * hz:.4g} Hz" if u["frequency"] > 0 else "non-oscillating"
            dbl = "never (on the boundary)" if not math.isfinite(u["doubling_time"]) else \
                f"every {u['doubling_time'] * 1e3:.4g} ms"
            lines.append(f"  unstable pole: grows at {u['growth_rate']:.4g} 1/s, {kind}; the amplitude doubles {dbl}")
        lines.append("  (margins, bandwidths and static stiffness of an unstable loop describe no usable response: "
                     "not given)")
    if rep["friction"] is not None:
        lines.append(f"friction                             {rep['friction']['verdict']}")
    return lines


def _text(rep: dict[str, Any], name: str) -> str:
    hz = 1.0 / (2.0 * math.pi)
    f = rep["frequency"]
    lines = [f"{name}: linear model about the {rep['operating_point']['source']} "
             f"(x = {rep['operating_point']['x'] * 1e3:.3f} mm, p1 = {rep['operating_point']['p1'] / 1e6:.3f} MPa, "
             f"p2 = {rep['operating_point']['p2'] / 1e6:.3f} MPa, "
             f"valve command {rep['operating_point']['valve_command']:.3g})"]
    if rep["undetermined"]:
        lines += ["", "closed loop                          undetermined: no linear verdict here"]
        lines += [f"  {u}" for u in rep["undetermined"]]
        lines += [f"note: {n}" for n in rep["notes"]]
        return "\n".join(lines)
    lines += ["", f"{'pole [1/s]':>28}  {'f_n [Hz]':>9}  {'zeta':>7}  mode"]
    for p in rep["poles"]:
        pole = f"{p['real']:.4g}" + (f" +/- {abs(p['imag']):.4g}j" if p["imag"] else "")
        lines.append(f"{pole:>28}  {p['natural_frequency'] * hz:9.2f}  {p['damping_ratio']:7.3f}  {p['mode']}")

    def fmt(v: float | None, scale: float, unit: str, spec: str = ".1f") -> str:
        return "n/a" if v is None else f"{v * scale:{spec}} {unit}"

    lines += ["",
              f"hydraulic natural frequency omega_h  {fmt(f['omega_h'], hz, 'Hz')}  (zeta_h "
              f"{fmt(f['zeta_h'], 1.0, '', '.3f').strip()}, plant)"]
    if rep["stability"]["stable"]:
        lines += [f"bandwidth -3 dB / -90 deg            {fmt(f['bandwidth_3db'], hz, 'Hz')} / "
                  f"{fmt(f['bandwidth_90deg'], hz, 'Hz')}",
                  f"gain margin / phase margin           "
                  f"{'inf' if f['gain_margin'] is None else format(20 * math.log10(f['gain_margin']), '.1f') + ' dB'}"
                  f" / {fmt(f['phase_margin'], 1.0, 'deg')}",
                  "static stiffness F_load / x          "
                  + ("infinite (integral action)" if f["static_stiffness_infinite"] else
                     fmt(f['static_stiffness'], 1.0, 'N/m', '.4g'))]
    lines += [f"valve Kq / Kc / Kp                   {rep['valve']['kq']:.4g} m^2/s / {rep['valve']['kc']:.4g} "
              f"m^3/(s Pa) / {fmt(rep['valve']['kp'], 1.0, 'Pa/m', '.4g')}"]
    lines += _verdict_lines(rep)
    lines += [f"note: {n}" for n in rep["notes"]]
    return "\n".join(lines)


def _write(out: Path, model: Any, rep: dict[str, Any], name: str) -> list[Path]:
    import numpy as np
    import pandas as pd

    from ..linear import frequency_analysis
    from ..linear.plots import plot_bode, plot_impedance

    (out / "summary.json").write_text(json.dumps(rep, indent=2) + "\n", encoding="utf-8")
    if model.undetermined:  # matrices that move with a regularisation width: none written
        return [out / "summary.json"]
    fa = frequency_analysis(model)
    plot_bode(fa, out / "bode.png", title=f"{name}: Bode")
    plot_impedance(fa, out / "impedance.png", title=f"{name}: output impedance")
    pd.DataFrame(rep["poles"]).to_csv(out / "poles.csv", index=False)
    arrays: dict[str, Any] = {"states": np.array(model.state_names)}
    for loop in ("closed", "plant"):
        a, b, c, d, ins, outs = model.matrices(loop)
        arrays.update({f"{loop}_A": a, f"{loop}_B": b, f"{loop}_C": c, f"{loop}_D": d,
                       f"{loop}_inputs": np.array(ins), f"{loop}_outputs": np.array(outs)})
    np.savez(out / "matrices.npz", **arrays)
    a, b, c, d, ins, outs = model.matrices("closed")
    st = list(model.state_names)
    for nm, m, rows, cols in (("A", a, st, st), ("B", b, st, ins), ("C", c, outs, st), ("D", d, outs, ins)):
        pd.DataFrame(m, index=list(rows), columns=list(cols)).to_csv(out / f"{nm}.csv", float_format="%.17g")
    return [out / n for n in ("summary.json", "bode.png", "impedance.png", "poles.csv", "matrices.npz",
                              "A.csv", "B.csv", "C.csv", "D.csv")]


def cmd_linearize(args: argparse.Namespace) -> int:
    """Run ``hydroact linearize``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit code.
    """
    from ..config import read_config
    from ..linear import linear_model, state_at
    from ..simulate import simulate
    from ..units import parse_value

    source, preset, config = resolve_source(args.config, args.preset)
    cfg = read_config(source, args.overrides)
    prepare_out(args.out, args.overwrite)
    announce_compilation()
    act = cfg.actuator
    if args.at_time is not None:
        t = parse_value(args.at_time, "s", "--at-time")
        exp = cfg.experiment(args.experiment)
        if not 0.0 <= t <= exp.duration:
            raise UserError(f"--at-time: {t:g} s lies outside the {args.experiment} experiment "
                            f"(0 .. {exp.duration:g} s)")
        model = linear_model(act, state_at(simulate(act, exp), t))
    else:
        model = linear_model(act)
    rep = linear_report(model)
    rep.update({"preset": preset, "config": config, "actuator": act.name, "overrides": list(args.overrides)})
    written = _write(args.out, model, rep, act.name) if args.out is not None else []
    if args.json:
        sys.stdout.write(json.dumps(rep) + "\n")
        return 0
    print(_text(rep, act.name))
    for p in written:
        print(f"wrote {p}")
    return 0
