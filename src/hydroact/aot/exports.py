"""What the ahead-of-time core exports: thin wrappers of the compiled functions, with their signatures.

Each wrapper calls one compiled function of the model or the solver (a numba dispatcher,
compiled with its own options exactly as the JIT compiles it) and writes what that function
returns into output arrays, since ``numba.pycc`` exports no tuples; the adapters of
:mod:`hydroact.aot` turn them back into the function's return values. Only the build imports
this module (it imports numba).

The arrays are C-contiguous with the dtypes the JIT path passes (``float64``, ``int64``
index arrays): the JIT compiles the same layouts, so the code is the same.
"""

from __future__ import annotations

from .. import physics as _physics
from ..model import rhs as _rhs
from ..model import steady as _steady
from ..solver import rodas as _rodas
from ..solver import rodas5 as _rodas5

__all__ = ["SIGNATURES"]

_A1, _A2, _I1 = "f8[::1]", "f8[:,::1]", "i8[::1]"


def _void(*args: str) -> str:
    return "void(" + ", ".join(args) + ")"


def integrate(p, tab, y0, t_out, bounds, imp, exl, rtol, atol, scale, h_init, h_max, max_steps, y_out,
              use_analytic, method, y_last, stats, info):
    """:func:`hydroact.solver.rodas.integrate`; ``info`` = (status, t_last)."""
    status, t, y, st = _rodas.integrate(p, tab, y0, t_out, bounds, imp, exl, rtol, atol, scale, h_init, h_max,
                                        max_steps, y_out, use_analytic, method)
    y_last[:] = y
    stats[:] = st
    info[0] = status
    info[1] = t


def integrate5(p, tab, y0, t_out, bounds, imp, exl, rtol, atol, scale, h_init, h_max, max_steps, y_out,
               use_analytic, y_last, stats, info):
    """:func:`hydroact.solver.rodas5.integrate5`; ``info`` = (status, t_last)."""
    status, t, y, st = _rodas5.integrate5(p, tab, y0, t_out, bounds, imp, exl, rtol, atol, scale, h_init, h_max,
                                          max_steps, y_out, use_analytic)
    y_last[:] = y
    stats[:] = st
    info[0] = status
    info[1] = t


def solve_rest(p, tab, guess, free, row, scale, lo, hi, tol, y, info):
    """:func:`hydroact.model.steady.solve_rest`; ``info`` = (status, worst, method)."""
    status, y_found, worst, method = _steady.solve_rest(p, tab, guess, free, row, scale, lo, hi, tol)
    y[:] = y_found
    info[0] = status
    info[1] = worst
    info[2] = method


def newton(y, p, tab, free, row, scale, lo, hi, shift, lam_rest, tol, max_iter, info):
    """:func:`hydroact.model.steady.newton` (``y`` updated in place); ``info`` = (status, worst, iterations)."""
    status, worst, iters = _steady.newton(y, p, tab, free, row, scale, lo, hi, shift, lam_rest, tol, max_iter)
    info[0] = status
    info[1] = worst
    info[2] = iters


def bracket_rest(p, tab, guess, outer, lo, hi, y):
    """:func:`hydroact.model.steady.bracket_rest`; returns ``found``, the state goes to ``y``."""
    found, y_found = _steady.bracket_rest(p, tab, guess, outer, lo, hi)
    y[:] = y_found
    return found


def rest_residual(y, p, tab, free, row, dy, r):
    """:func:`hydroact.model.steady.rest_residual`."""
    return _steady.rest_residual(y, p, tab, free, row, dy, r)


def evaluate(t, y, p, tab, t_seg, dy, out, want_out):
    """:func:`hydroact.model.rhs.evaluate`."""
    _rhs.evaluate(t, y, p, tab, t_seg, dy, out, want_out)


def rhs(t, y, p, tab, t_seg, dy):
    """:func:`hydroact.model.rhs.rhs`."""
    _rhs.rhs(t, y, p, tab, t_seg, dy)


def evaluate_light(times, states, p, tab, mids, out):
    """:func:`hydroact.model.rhs.evaluate_light`."""
    _rhs.evaluate_light(times, states, p, tab, mids, out)


def evaluate_outputs(times, states, p, tab, mids, out):
    """:func:`hydroact.model.rhs.evaluate_outputs`."""
    _rhs.evaluate_outputs(times, states, p, tab, mids, out)


def orifice_flow(area, dp, cd, rho, p_lam):
    """:func:`hydroact.physics.orifice_flow`."""
    return _physics.orifice_flow(area, dp, cd, rho, p_lam)


#: Exported name -> (wrapper, numba signature).
SIGNATURES = {
    "integrate": (integrate, _void(_A1, _A2, _A1, _A1, _A1, _I1, _I1, "f8", _A1, _A1, "f8", "f8", "i8", _A2, "b1",
                                   "i8", _A1, _I1, _A1)),
    "integrate5": (integrate5, _void(_A1, _A2, _A1, _A1, _A1, _I1, _I1, "f8", _A1, _A1, "f8", "f8", "i8", _A2, "b1",
                                     _A1, _I1, _A1)),
    "solve_rest": (solve_rest, _void(_A1, _A2, _A1, _I1, _A1, _A1, _A1, _A1, "f8", _A1, _A1)),
    "newton": (newton, _void(_A1, _A1, _A2, _I1, _A1, _A1, _A1, _A1, _A1, "f8", "f8", "i8", _A1)),
    "bracket_rest": (bracket_rest, f"b1({_A1}, {_A2}, {_A1}, i8, f8, f8, {_A1})"),
    "rest_residual": (rest_residual, f"f8({_A1}, {_A1}, {_A2}, {_I1}, {_A1}, {_A1}, {_A1})"),
    "evaluate": (evaluate, _void("f8", _A1, _A1, _A2, "f8", _A1, _A1, "b1")),
    "rhs": (rhs, _void("f8", _A1, _A1, _A2, "f8", _A1)),
    "evaluate_light": (evaluate_light, _void(_A1, _A2, _A1, _A2, _A1, _A2)),
    "evaluate_outputs": (evaluate_outputs, _void(_A1, _A2, _A1, _A2, _A1, _A2)),
    "orifice_flow": (orifice_flow, "f8(f8, f8, f8, f8, f8)"),
}
