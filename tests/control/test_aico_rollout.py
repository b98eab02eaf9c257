"""AICO's rollout of the new mode (Algorithm 2, step 5) and its divergence checks.

The closed loop ``u_t = o_t + O_t x_t`` on ``x_{t+1} = A_t x_t + a_t + B_t u_t`` is compared
with a plain python loop (1e-12 relative: the same products in another order); the blow-up
threshold and the reported step are checked at their boundaries. Seed 5.
"""

from __future__ import annotations

import re
from typing import Any

import casadi as ca
import numpy as np
import pytest

from ocskills.control.aico import rollout
from ocskills.control.aico.rollout import (
    BLOWUP,
    blowup_error,
    check_blowup,
    simulate_mode,
    simulate_steps,
)
from ocskills.control.dense_kernels import affine_rollout
from ocskills.control.dynamics.compiled_dynamics import compiled_dynamics
from ocskills.control.dynamics.linear_dynamics import LinearDynamics
from ocskills.core.exceptions import DivergenceError
from ocskills.symbolic.ode import OdeDynamics


def diverged(step: int, blowup: float = BLOWUP) -> str:
    return "^" + re.escape(
        f"AICO iteration diverged: the simulated state at step {step} is non-finite or "
        f"exceeds {blowup:.0e}; try a learning rate eta < 1, a better initial trajectory or "
        "larger control costs") + "$"


def closed_loop(seed: int = 5, T: int = 6) -> dict[str, Any]:
    rng = np.random.default_rng(seed)
    n, m = 3, 2
    return {"A": np.eye(n) + 0.1 * rng.standard_normal((T, n, n)),
            "a": rng.standard_normal((T, n)), "B": rng.standard_normal((T, n, m)),
            "o": rng.standard_normal((T, m)), "O": 0.1 * rng.standard_normal((T, m, n)),
            "x0": rng.standard_normal(n)}


def python_loop(d: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    T = d["o"].shape[0]
    X, U = [d["x0"]], []
    for t in range(T):
        U.append(d["o"][t] + d["O"][t] @ X[t])
        X.append(d["A"][t] @ X[t] + d["a"][t] + d["B"][t] @ U[t])
    return np.array(X), np.array(U)


def rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / np.abs(b).max())


@pytest.mark.parametrize("c_code", [True, False])
def test_linear_rollout_is_the_closed_loop(c_code: bool) -> None:
    d = closed_loop()
    X_ref, U_ref = python_loop(d)
    X, U = simulate_mode(None, d["x0"], d["o"], d["O"], d["A"], d["a"], d["B"], True,  # type: ignore[arg-type]
                         c_code=c_code)
    assert X.shape == (7, 3) and U.shape == (6, 2)
    assert rel(X, X_ref) < 1e-12 and rel(U, U_ref) < 1e-12


def test_nonlinear_rollout_uses_the_dynamics() -> None:
    """``simulate="nonlinear"`` steps ``dynamics.step``, not the (here different) linear model."""
    d = closed_loop()
    dyn = LinearDynamics(d["A"][0], d["B"][0], d["a"][0])  # time-invariant: differs from A_t
    X, U = simulate_mode(dyn, d["x0"], d["o"], d["O"], d["A"], d["a"], d["B"], False)
    const = dict(d, A=np.repeat(d["A"][:1], 6, 0), a=np.repeat(d["a"][:1], 6, 0),
                 B=np.repeat(d["B"][:1], 6, 0))
    X_ref, U_ref = python_loop(const)
    assert rel(X, X_ref) < 1e-12 and rel(U, U_ref) < 1e-12


def test_check_blowup_reports_the_first_bad_step() -> None:
    X = np.zeros((6, 2))
    X[0] = np.nan  # x_0 is given, never checked
    X[3, 1] = BLOWUP  # at the threshold: fine
    X[2, 0] = -BLOWUP
    check_blowup(X)
    X[4, 0] = np.nextafter(BLOWUP, np.inf)
    with pytest.raises(DivergenceError, match=diverged(4)):
        check_blowup(X)
    X[2, 1] = np.nan
    with pytest.raises(DivergenceError, match=diverged(2)):
        check_blowup(X)
    X = np.zeros((3, 2))
    X[1, 0] = -np.inf
    with pytest.raises(DivergenceError, match=diverged(1)):
        check_blowup(X)
    X = np.zeros((3, 2))
    X[2, 1] = 2.0
    check_blowup(X, 2.0)
    with pytest.raises(DivergenceError, match=diverged(2, 1.5)):
        check_blowup(X, 1.5)


def test_blowup_error_message() -> None:
    err = blowup_error(7, 1e5)
    assert isinstance(err, DivergenceError)
    assert re.match(diverged(7, 1e5), str(err))
    assert re.match(diverged(3), str(blowup_error(3)))


@pytest.mark.parametrize("c_code", [True, False])
def test_linear_rollout_blowup_threshold_is_passed(c_code: bool) -> None:
    """x_{t+1} = 2 x_t from 1: states 2, 4, 8; a threshold of 4 stops at step 3."""
    T = 3
    A, a, B = np.full((T, 1, 1), 2.0), np.zeros((T, 1)), np.zeros((T, 1, 1))
    o, O = np.zeros((T, 1)), np.zeros((T, 1, 1))  # noqa: E741
    X, _ = simulate_mode(None, np.ones(1), o, O, A, a, B, True, 8.0, c_code)  # type: ignore[arg-type]
    np.testing.assert_array_equal(X[:, 0], [1.0, 2.0, 4.0, 8.0])
    with pytest.raises(DivergenceError, match=diverged(3, 4.0)):
        simulate_mode(None, np.ones(1), o, O, A, a, B, True, 4.0, c_code)  # type: ignore[arg-type]
    dyn = LinearDynamics(np.full((1, 1), 2.0), np.zeros((1, 1)))
    X, _ = simulate_mode(dyn, np.ones(1), o, O, A, a, B, False, 8.0, c_code)
    np.testing.assert_array_equal(X[:, 0], [1.0, 2.0, 4.0, 8.0])
    with pytest.raises(DivergenceError, match=diverged(3, 4.0)):
        simulate_mode(dyn, np.ones(1), o, O, A, a, B, False, 4.0, c_code)


def test_simulate_steps_checks_every_state() -> None:
    """The step-by-step rollout stops at the first state beyond the threshold or non-finite."""
    dyn = LinearDynamics(np.full((1, 1), 2.0), np.ones((1, 1)))
    o, O = np.zeros((3, 1)), np.zeros((3, 1, 1))  # noqa: E741
    X, U = simulate_steps(dyn, np.ones(1), o, O, 8.0)
    np.testing.assert_array_equal(X[:, 0], [1.0, 2.0, 4.0, 8.0])
    np.testing.assert_array_equal(U, o)
    with pytest.raises(DivergenceError, match=diverged(2, 3.0)):
        simulate_steps(dyn, np.ones(1), o, O, 3.0)
    o[1] = np.nan
    with pytest.raises(DivergenceError, match=diverged(2)):
        simulate_steps(dyn, np.ones(1), o, O)
    X, U = simulate_steps(dyn, np.ones(1), np.ones((2, 1)), np.full((2, 1, 1), 0.5))
    np.testing.assert_array_equal(U[:, 0], [1.5, 2.75])  # u_t = o_t + O_t x_t
    np.testing.assert_array_equal(X[:, 0], [1.0, 3.5, 9.75])



# --- the compiled nonlinear rollout of a CasADi model (``simulate="nonlinear"``) -------------
# A broken compiled rollout falls back to ``simulate_steps``, which gives the same trajectory,
# so these tests make the fall-back fail, or spy on the compiled call, to see which path ran.


def _pendulum() -> OdeDynamics:
    """``x = (q, qd)``, ``qdd = -sin(q) - 0.1 qd + u``, rk4 at 0.05 s: nonlinear, stable."""
    return OdeDynamics(lambda x, u: ca.vertcat(x[1], -ca.sin(x[0]) - 0.1 * x[1] + u[0]),
                       2, 1, 0.05, "rk4", name="rollout_pendulum")


def _doubling() -> OdeDynamics:
    """Euler with ``dt = 1`` on ``xdot = x``: ``x_{t+1} = 2 x_t`` (states 1, 2, 4, 8 ...)."""
    return OdeDynamics(lambda x, u: x + 0.0 * u, 1, 1, 1.0, "euler", name="rollout_doubling")


def _steps(dyn: OdeDynamics, x0: np.ndarray, o: np.ndarray,
           O: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # noqa: E741
    """The closed loop ``u_t = o_t + O_t x_t``, ``x_{t+1} = dyn.step(x_t, u_t)`` in python."""
    X, U = [x0], []
    for t in range(o.shape[0]):
        U.append(o[t] + O[t] @ X[t])
        X.append(np.asarray(dyn.step(X[t], U[t])))
    return np.array(X), np.array(U)


def _no_fallback(monkeypatch: pytest.MonkeyPatch) -> None:
    def fail(*args: Any, **kwargs: Any) -> None:
        raise AssertionError("simulate_steps called: the compiled rollout was not used")
    monkeypatch.setattr(rollout, "simulate_steps", fail)


NAN = np.full(1, np.nan)  # the linearized model, unused by the nonlinear rollout


@pytest.mark.parametrize("T", [1, 7])
@pytest.mark.parametrize("c_code", [True, False])
def test_compiled_nonlinear_rollout_is_used_and_equals_the_steps(
        T: int, c_code: bool, monkeypatch: pytest.MonkeyPatch) -> None:
    """A finite compiled rollout is returned as is; it equals ``dynamics.step``'s to 1e-12.

    Seed 5, ``|o_t| <= 1``, ``|O_t| <= 0.5``, ``x_0 = (0.3, -0.2)``; the torque bounds of the
    compiled law are infinite (no clipping). ``T = 1`` is the shortest horizon with a compiled
    rollout.
    """
    dyn = _pendulum()
    rng = np.random.default_rng(5)
    o, O = rng.uniform(-1.0, 1.0, (T, 1)), 0.5 * rng.uniform(-1.0, 1.0, (T, 1, 2))  # noqa: E741
    x0 = np.array([0.3, -0.2])
    X_ref, U_ref = _steps(dyn, x0, o, O)
    _no_fallback(monkeypatch)
    X, U = simulate_mode(dyn, x0, o, O, NAN, NAN, NAN, False, c_code=c_code)
    assert X.shape == (T + 1, 2) and U.shape == (T, 1)
    assert rel(X, X_ref) < 1e-12 and rel(U, U_ref) < 1e-12


def test_compiled_rollout_is_asked_for_c_code(monkeypatch: pytest.MonkeyPatch) -> None:
    """``c_code`` (default True) is passed on to the compiled rollout; the linear default too.

    The C-compiled step exists only after :data:`C_AFTER_CALLS` linearizations (and equals the
    virtual machine's bit for bit), so the flag is checked on the call.
    """
    dyn = _pendulum()
    fast = compiled_dynamics(dyn)
    assert fast is not None
    seen: list[Any] = []
    real = fast.rollout_feedback

    def spy(*args: Any, **kwargs: Any) -> tuple[np.ndarray, np.ndarray]:
        seen.append(kwargs.get("c_code", "missing"))
        return real(*args, **kwargs)
    monkeypatch.setattr(fast, "rollout_feedback", spy)
    o, O = np.zeros((3, 1)), np.zeros((3, 1, 2))  # noqa: E741
    for kw in ({}, {"c_code": True}, {"c_code": False}):
        simulate_mode(dyn, np.array([0.3, 0.0]), o, O, NAN, NAN, NAN, False, **kw)
    assert seen == [True, True, False]
    calls: list[int] = []

    def affine_spy(A_cl: np.ndarray, a_cl: np.ndarray, X: np.ndarray) -> None:
        calls.append(len(A_cl))
        affine_rollout(A_cl, a_cl, X)
    monkeypatch.setattr(rollout, "affine_rollout", affine_spy)
    A, a, B = np.ones((3, 1, 1)), np.zeros((3, 1)), np.zeros((3, 1, 1))
    simulate_mode(None, np.zeros(1), o[:, :1], O[:, :, :1], A, a, B, True)  # type: ignore[arg-type]
    assert calls == [3]  # the numba loop by default


def test_compiled_rollout_threshold_and_empty_horizon(monkeypatch: pytest.MonkeyPatch) -> None:
    """``x_{t+1} = 2 x_t`` from 1: a state at the threshold is kept, one beyond it raises.

    The compiled states 2, 4, 8 stay finite, so only the threshold decides: 8 <= 8 is returned
    without the fall-back; with 4 the fall-back must name step 3. ``T = 0`` returns ``x_0``.
    """
    dyn = _doubling()
    o, O = np.zeros((3, 1)), np.zeros((3, 1, 1))  # noqa: E741
    with pytest.raises(DivergenceError, match=diverged(3, 4.0)):
        simulate_mode(dyn, np.ones(1), o, O, NAN, NAN, NAN, False, 4.0)
    _no_fallback(monkeypatch)
    X, U = simulate_mode(dyn, np.ones(1), o, O, NAN, NAN, NAN, False, 8.0)
    np.testing.assert_array_equal(X[:, 0], [1.0, 2.0, 4.0, 8.0])
    np.testing.assert_array_equal(U, o)
    monkeypatch.setattr(rollout, "simulate_steps", simulate_steps)
    X, U = simulate_mode(dyn, np.array([1.5]), o[:0], O[:0], NAN, NAN, NAN, False)
    np.testing.assert_array_equal(X, [[1.5]])
    assert U.shape == (0, 1)
