"""Every compiled function of the model and the integrator chooses its ``fastmath`` flags itself.

numba lets a compiled callee that does not set ``fastmath`` inherit its caller's flags
(the integrator's FMA contraction), and the on-disk cache then keeps whichever version
was compiled first in some process. The right-hand side and the analytic Jacobian would
then differ in the last bit between runs and processes (seen before: a rest-state
Newton and a sweep's resume that no longer matched bit for bit). The model's kernels
must compile without fastmath, so that ``rhs()`` and its Jacobian are the same
arithmetic wherever they are called from.
"""

from __future__ import annotations

import importlib

import pytest
from numba.core.registry import CPUDispatcher

SOLVER = ["hydroact.solver.domain", "hydroact.solver.problems", "hydroact.solver.rodas", "hydroact.solver.tsit5",
          "hydroact.solver.rosw", "hydroact.solver.rodas5", "hydroact.linalg"]
MODEL = ["hydroact.physics", "hydroact.model.rhs", "hydroact.model.jacobian", "hydroact.model.control_laws",
         "hydroact.model.steady"]


def compiled_functions(name: str) -> dict[str, CPUDispatcher]:
    """The numba dispatchers a module defines (not those it imports)."""
    mod = importlib.import_module(name)
    return {k: v for k, v in vars(mod).items()
            if isinstance(v, CPUDispatcher) and v.py_func.__module__ == name}


@pytest.mark.parametrize("name", SOLVER + MODEL)
def test_every_compiled_function_sets_fastmath(name: str) -> None:
    funcs = compiled_functions(name)
    assert funcs, f"{name} defines no compiled function"
    missing = sorted(k for k, f in funcs.items() if "fastmath" not in f.targetoptions)
    assert not missing, f"{name}: fastmath inherited from the caller in {missing}"


@pytest.mark.parametrize("name", MODEL + ["hydroact.solver.domain", "hydroact.solver.problems"])
def test_model_and_domain_kernels_compile_without_fastmath(name: str) -> None:
    for k, f in compiled_functions(name).items():
        assert f.targetoptions["fastmath"] is False, f"{name}.{k}"
