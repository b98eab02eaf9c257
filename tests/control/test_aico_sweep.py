"""AICO's local model and sweep set-up (Algorithm 2 steps 2-4): noise, limits, task messages.

Hand-made inputs (no seeds) unless stated; exact comparisons where both sides compute the same
floating-point operations, messages matched in full.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from exact_message import full

from ocskills.control.aico import riccati_kernel as rk
from ocskills.control.aico import riccati_messages as rm
from ocskills.control.aico.driver import aico
from ocskills.control.aico.sweep import (
    limit_terms,
    local_model,
    message_sweep,
    process_noise_covariance,
)
from ocskills.control.costs.quadratic_cost import QuadraticCost
from ocskills.control.costs.trajectory_cost import QuadraticModel
from ocskills.control.dynamics.linear_dynamics import random_lq_problem
from ocskills.core.exceptions import ConfigError, ShapeError

# -- process noise Q_t of eq. (8.12) ------------------------------------------------------------


def test_process_noise_forms() -> None:
    """A scalar ``q`` is ``q I``, a vector its diagonal, a matrix or a (T, n, n) stack as is."""
    T, n = 3, 2
    M = np.array([[2.0, 0.5], [0.5, 1.0]])
    np.testing.assert_array_equal(process_noise_covariance(0.3, T, n), 0.3 * np.eye(n)[None]
                                  .repeat(T, 0))
    np.testing.assert_array_equal(process_noise_covariance([1.0, 2.0], T, n),
                                  np.diag([1.0, 2.0])[None].repeat(T, 0))
    np.testing.assert_array_equal(process_noise_covariance(M, T, n), M[None].repeat(T, 0))
    stack = np.stack([M, 2 * M, 3 * M])
    out = process_noise_covariance(stack, T, n)
    np.testing.assert_array_equal(out, stack)
    out[0, 0, 0] = -1.0  # a writable copy, not a view of the argument or a broadcast
    assert stack[0, 0, 0] == 2.0
    process_noise_covariance(M, T, n)[0, 0, 0] = 5.0


@pytest.mark.parametrize(("value", "message"), [
    (np.ones(3), "process_noise must have shape (2,), got shape (3,)"),
    (np.ones((3, 3)), "process_noise must have shape (2, 2), got shape (3, 3)"),
    (np.ones((2, 2, 2)), "process_noise must have shape (3, 2, 2), got shape (2, 2, 2)"),
])
def test_process_noise_shapes(value: np.ndarray, message: str) -> None:
    with pytest.raises(ShapeError, match=full(message)):
        process_noise_covariance(value, 3, 2)


def test_process_noise_symmetry_and_definiteness_boundaries() -> None:
    """Symmetric to rtol 1e-10 / atol 1e-14; eigenvalues down to -1e-12 max(1, max |Q|)."""
    process_noise_covariance([[1.0, 1e-15], [0.0, 1.0]], 1, 2)  # within atol
    process_noise_covariance([[1e4, 1e4 + 1e-7], [1e4, 1e4 + 1.0]], 1, 2)  # within rtol
    with pytest.raises(ConfigError, match=full("process_noise must be symmetric")):
        process_noise_covariance([[1.0, 1e-12], [0.0, 1.0]], 1, 2)
    with pytest.raises(ConfigError, match=full("process_noise must be symmetric")):
        process_noise_covariance([[1e4, 1e4 + 1e-3], [1e4, 1e4 + 1.0]], 1, 2)  # 1e-7 relative
    psd = full("process_noise must be positive semi-definite (a covariance)")
    process_noise_covariance(np.diag([1.0, -0.9e-12]), 1, 2)
    process_noise_covariance(np.diag([1.0, -1e-12]), 1, 2)  # at the bound
    process_noise_covariance(np.diag([-0.9e-12, -0.9e-12]), 1, 2)
    with pytest.raises(ConfigError, match=psd):
        process_noise_covariance(np.diag([1.0, -1.1e-12]), 1, 2)
    process_noise_covariance(np.diag([1e3, -0.9e-9]), 1, 2)  # the bound scales with max |Q|
    with pytest.raises(ConfigError, match=psd):
        process_noise_covariance(np.diag([1e3, -1.1e-9]), 1, 2)
    with pytest.raises(ConfigError, match=psd):
        process_noise_covariance(-0.5, 2, 2)


# -- limits (eq. (8.17) and the joint limits of the ch. 8 appendix) ----------------------------


def test_limit_terms_broadcast_and_validate() -> None:
    lim = limit_terms(None, 2.0, [1.0, 3.0], [-1.0, -2.0, -3.0], None, 5.0, 2, 3)
    np.testing.assert_array_equal(lim.u_low, [-np.inf, -np.inf])
    np.testing.assert_array_equal(lim.u_high, [2.0, 2.0])
    np.testing.assert_array_equal(lim.u_weight, [1.0, 3.0])
    np.testing.assert_array_equal(lim.x_low, [-1.0, -2.0, -3.0])
    np.testing.assert_array_equal(lim.x_high, [np.inf] * 3)
    np.testing.assert_array_equal(lim.x_weight, [5.0] * 3)
    lim.u_weight[0] = 7.0  # own arrays, not read-only broadcasts
    lim.x_high[0] = 7.0


@pytest.mark.parametrize(("u_weight", "x_weight", "message"), [
    (0.0, 1.0, "torque_limit_weight must be positive and finite, got 0.0"),
    ([1.0, -1.0], 1.0, "torque_limit_weight must be positive and finite, got [1.0, -1.0]"),
    (1.0, np.inf, "state_limit_weight must be positive and finite, got inf"),
    (1.0, np.nan, "state_limit_weight must be positive and finite, got nan"),
    ([1.0, 2.0, 3.0], 1.0,
     "torque_limit_weight must be a scalar or have 2 entries, got shape (3,)"),
    (1.0, np.ones((3, 1)),
     "state_limit_weight must be a scalar or have 3 entries, got shape (3, 1)"),
])
def test_limit_weights_are_checked(u_weight: Any, x_weight: Any, message: str) -> None:
    with pytest.raises(ConfigError, match=full(message)):
        limit_terms(None, None, u_weight, None, None, x_weight, 2, 3)


def test_limit_weights_of_the_wrong_size_raise_config_error_from_aico() -> None:
    """Defect fixed: a weight vector of the wrong length raised numpy's broadcast ValueError."""
    dyn, cost, x0 = random_lq_problem(1, T=5)
    with pytest.raises(ConfigError, match=full(
            "torque_limit_weight must be a scalar or have 2 entries, got shape (3,)")):
        aico(dyn, cost, x0, torque_limit_weight=[1.0, 2.0, 3.0])
    with pytest.raises(ConfigError, match=full(
            "state_limit_weight must be a scalar or have 4 entries, got shape (7,)")):
        aico(dyn, cost, x0, state_limit_weight=np.ones(7))


def test_limit_bounds_name_the_limit() -> None:
    with pytest.raises(Exception, match=full(
            "torque limits: lower bound 1 > upper bound 0 at index 0; each lower bound must "
            "not exceed its upper bound")):
        limit_terms([1.0, 1.0], [0.0, 0.0], 1.0, None, None, 1.0, 2, 3)
    with pytest.raises(Exception, match=full(
            "state limits: lower bound 1 > upper bound 0 at index 2; each lower bound must "
            "not exceed its upper bound")):
        limit_terms(None, None, 1.0, [0.0, 0.0, 1.0], [1.0, 1.0, 0.0], 1.0, 2, 3)


def test_limit_penalty_sums_active_terms() -> None:
    """``sum w (value - bound)^2`` over the active entries of X and U, weights per entry."""
    lim = limit_terms([-1.0], [1.0], [4.0], [0.0, -np.inf], [1.0, np.inf], [2.0, 3.0], 1, 2)
    X = np.array([[0.5, 9.0], [1.5, -9.0], [-2.0, 0.0]])  # inside, above 0.5, below 2
    U = np.array([[3.0], [-1.5]])  # above by 2, below by 0.5
    expected = 4.0 * (2.0**2 + 0.5**2) + 2.0 * (0.5**2 + 2.0**2)
    assert lim.penalty(X, U) == pytest.approx(expected, rel=1e-15)


# -- local model (eqs. (8.13), (8.17)) ----------------------------------------------------------


class CrossCost(QuadraticCost):
    """A quadratic cost with a constant cross term ``l_ux = c``."""

    def __init__(self, c: float, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.c = c

    def quadratize(self, X: Any, U: Any) -> QuadraticModel:
        qm = super().quadratize(X, U)
        return qm._replace(lux=np.full_like(qm.lux, self.c))


def test_cross_terms_threshold_is_relative_to_the_largest_curvature() -> None:
    """``|l_ux| <= 1e-10 max(1, |l_xx|, |l_uu|)`` is accepted (round-off), more is refused."""
    lim = limit_terms(None, None, 1.0, None, None, 1.0, 1, 2)
    X, U = np.zeros((4, 2)), np.zeros((3, 1))
    big = 1e3 * np.eye(2)  # l_xx = 2e3
    local_model(CrossCost(1.9e-7, big, np.eye(1), 3), X, U, lim)
    with pytest.raises(ConfigError, match=full(
            "AICO needs a cost without state-control cross terms (l_ux = 0), since it "
            "factorises P(z_t | x_t, u_t) = P(z_t | x_t) P(u_t) (eqs. (8.13), (8.14)); use "
            "iLQG instead")):
        local_model(CrossCost(2.1e-7, big, np.eye(1), 3), X, U, lim)
    local_model(CrossCost(1e-10, 1e-3 * np.eye(2), 1e-3 * np.eye(1), 3), X, U, lim)  # equal
    with pytest.raises(ConfigError, match="cross terms"):
        local_model(CrossCost(1.1e-10, 1e-3 * np.eye(2), 1e-3 * np.eye(1), 3), X, U, lim)
    # the largest curvature may be the control's: l_uu = 2e3
    local_model(CrossCost(1.9e-7, np.eye(2), 1e3 * np.eye(1), 3), X, U, lim)
    with pytest.raises(ConfigError, match="cross terms"):
        local_model(CrossCost(2.1e-7, np.eye(2), 1e3 * np.eye(1), 3), X, U, lim)


class NegativeAtStep2(QuadraticCost):
    """``l_uu = -1`` at step 2 (``H_2 = -0.5``), 2 elsewhere."""

    def quadratize(self, X: Any, U: Any) -> QuadraticModel:
        qm = super().quadratize(X, U)
        luu = np.array(qm.luu)
        luu[2] = -1.0
        return qm._replace(luu=luu)


def test_non_positive_control_cost_names_the_step() -> None:
    cost = NegativeAtStep2(np.eye(2), np.eye(1), 3)
    lim = limit_terms(None, None, 1.0, None, None, 1.0, 1, 2)
    with pytest.raises(ConfigError, match=full(
            "AICO needs a positive definite control cost (H_t = l_uu / 2 > 0, eq. (8.14)); "
            "step 2 has smallest eigenvalue -0.5")):
        local_model(cost, np.zeros((4, 2)), np.zeros((3, 1)), lim)
    # the torque-limit term makes it positive where the limit is active
    lim = limit_terms(None, [0.0], 1.0, None, None, 1.0, 1, 2)
    _, _, prior = local_model(cost, np.zeros((4, 2)), np.ones((3, 1)), lim)
    np.testing.assert_allclose(prior.H_hat[:, 0, 0], [2.0, 2.0, 0.5], rtol=0, atol=1e-15)
    assert prior.upper_active[:, 0].tolist() == [True, True, True]


# -- the sweep's settings reach the passes -------------------------------------------------------


def _sweep_inputs() -> dict[str, np.ndarray]:
    rng = np.random.default_rng(3)
    T, n, m = 5, 3, 2
    G = rng.standard_normal((T + 1, n, n))
    return {"A": np.eye(n) + 0.2 * rng.standard_normal((T, n, n)),
            "a": rng.standard_normal((T, n)), "B": rng.standard_normal((T, n, m)),
            "R": np.einsum("tij,tkj->tik", G, G) / n, "r": rng.standard_normal((T + 1, n)),
            "H_hat": np.broadcast_to(np.eye(m), (T, m, m)).copy(),
            "h": rng.standard_normal((T, m)),
            "Q": np.broadcast_to(1e-2 * np.eye(n), (T, n, n)).copy(),
            "x0": rng.standard_normal(n)}


@pytest.mark.parametrize("compiled", [True, False])
def test_message_sweep_uses_the_prior_precision_and_the_chosen_path(
        compiled: bool, monkeypatch: pytest.MonkeyPatch) -> None:
    """``alpha_0 = N[x | S_0 x_0, S_0]`` with ``S_0 = prior_precision I``; ``compiled`` picks
    the kernels or the reference loops (seed 3; the two agree to 1e-10 relative)."""
    d = _sweep_inputs()
    called: list[str] = []
    for module, name in [(rk, "backward_kernel"), (rk, "forward_kernel"),
                         (rm, "_backward_reference"), (rm, "_forward_steps")]:
        original = getattr(module, name)

        def spy(*args: Any, _f: Any = original, _n: str = name) -> Any:
            called.append(_n)
            return _f(*args)

        monkeypatch.setattr(module, name, spy)
    sw = message_sweep(d["A"], d["a"], d["B"], d["R"], d["r"], d["H_hat"], d["h"], d["Q"],
                       d["x0"], prior_precision=7.0, compiled=compiled)
    assert called[:2] == (["backward_kernel", "forward_kernel"] if compiled
                          else ["_backward_reference", "_forward_steps"])
    assert sw.S is not None and sw.s is not None
    np.testing.assert_array_equal(sw.S[0], 7.0 * np.eye(3))
    _, _, ctrl = rm.backward_pass(d["r"], d["R"], d["A"], d["a"], d["B"], d["H_hat"], d["h"],
                                  d["Q"], compiled)
    np.testing.assert_array_equal(sw.M, ctrl.M)  # the record keeps M and the local model
    assert sw.r is d["r"] and sw.R is d["R"] and sw.h is d["h"] and sw.H_hat is d["H_hat"]
    np.testing.assert_allclose(sw.s[0], 7.0 * d["x0"], rtol=1e-15, atol=0)
    none = message_sweep(d["A"], d["a"], d["B"], d["R"], d["r"], d["H_hat"], d["h"], d["Q"],
                         d["x0"], compute_beliefs=False, compiled=compiled)
    assert none.s is None and none.S is None and none.belief_mean is None
    np.testing.assert_allclose(none.O, sw.O, rtol=0, atol=1e-12 * np.abs(sw.O).max())
    # the passes' and the sweep's own default is the kernels
    called.clear()
    rm.backward_pass(d["r"], d["R"], d["A"], d["a"], d["B"], d["H_hat"], d["h"], d["Q"])
    rm.forward_pass(sw.S[0] @ d["x0"], sw.S[0], d["r"], d["R"], np.linalg.inv(d["A"]), d["a"],
                    d["B"], d["H_hat"], d["h"], d["Q"])
    message_sweep(d["A"], d["a"], d["B"], d["R"], d["r"], d["H_hat"], d["h"], d["Q"], d["x0"])
    assert called == ["backward_kernel", "forward_kernel"] * 2
