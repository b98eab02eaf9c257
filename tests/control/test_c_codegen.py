"""CasADi functions compiled to C give the virtual machine's results bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.control.dynamics.c_codegen import c_compiler, compiled_c_function
from ocskills.control.dynamics.compiled_dynamics import (
    CompiledDynamics,
    _evaluate,
    compiled_dynamics,
)
from ocskills.core.exceptions import ShapeError
from ocskills.robots.catalog import robot_spec
from ocskills.symbolic.model import SymbolicModel


def _acrobot() -> CompiledDynamics:
    dyn = SymbolicModel.from_spec(robot_spec("acrobot")).discrete(0.02, "semi_implicit_euler")
    fast = compiled_dynamics(dyn)
    assert fast is not None
    return fast


def test_compiled_linearization_equals_the_virtual_machine(
        tmp_path: object, monkeypatch: pytest.MonkeyPatch) -> None:
    if c_compiler() is None:
        pytest.skip("no C compiler: the virtual machine is used")
    monkeypatch.setenv("OCSKILLS_CACHE", str(tmp_path))
    fast = _acrobot()
    assert fast.compile_c()
    rng = np.random.default_rng(0)
    # the acrobot has one control: with two (as before session 10) CasADi read half of U and
    # left half of the roll-outs' Un unwritten, so the comparison below compared garbage
    # (it failed about one run in five); _evaluate now refuses a size that is not the input's
    assert (fast.n_x, fast.n_u) == (4, 1)
    X, U = rng.standard_normal((30, 4)), 3.0 * rng.standard_normal((30, 1))
    got = fast.linearize(X, U, c_code=True)
    want = fast.linearize(X, U, c_code=False)
    for g, w in zip(got, want, strict=True):
        np.testing.assert_array_equal(g, w)  # the same operations in the same order
    assert np.abs(want[1]).max() > 0 and np.abs(want[2]).max() > 0
    # the closed-loop rollouts of the line search, three step sizes, limits active
    k, K = rng.standard_normal((30, 1)), 0.1 * rng.standard_normal((30, 1, 4))
    alphas, lo, hi = np.array([1.0, 0.5, 0.1]), -np.ones(1), np.ones(1)
    got_r = fast.rollout_feedback(X, U, k, K, alphas, lo, hi, c_code=True)
    want_r = fast.rollout_feedback(X, U, k, K, alphas, lo, hi, c_code=False)
    for g, w in zip(got_r, want_r, strict=True):
        np.testing.assert_array_equal(g, w)
    assert np.any(np.abs(want_r[1]) == 1.0)  # clipped somewhere


def test_disabled_or_failing_compilation_keeps_the_virtual_machine(
        tmp_path: object, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("OCSKILLS_CACHE", str(tmp_path))
    fast = _acrobot()
    monkeypatch.setenv("OCSKILLS_CASADI_C", "0")
    assert c_compiler() is None and compiled_c_function(fast._lin) is None
    monkeypatch.setenv("OCSKILLS_CASADI_C", "1")
    monkeypatch.setenv("CC", "false")  # a "compiler" that fails
    assert compiled_c_function(fast._lin) is None


def test_evaluate_refuses_arrays_of_another_size() -> None:
    """A CasADi buffer reads (and writes) exactly its input's (output's) number of entries, so an
    array of another size was read in part or left in part as ``np.empty`` garbage (the test
    above compared such garbage for a one-control model given two controls)."""
    fast = _acrobot()
    X, U = np.zeros((5, 4)), np.zeros((5, 2))
    with pytest.raises(ShapeError, match=r"^map5_lin input i1 \(values\) must have shape "
                                         r"\(5,\), got shape \(10,\)$"):
        fast.linearize(X, U, c_code=False)
    fn = fast._get("open", 5)
    with pytest.raises(ShapeError, match=r"^open_loop output o0 \(values\) must have "
                                         r"shape \(20,\), got shape \(16,\)$"):
        _evaluate(fn, [np.zeros(4), np.zeros(5)], [np.empty((4, 4))])
    out = np.full((5, 4), np.nan)
    _evaluate(fn, [np.zeros(4), np.zeros(5)], [out])  # the right sizes: every entry written
    assert np.isfinite(out).all()
