"""AICO at small control costs (H down to 1e-9, Table 8.7): Riccati-form messages and the guard.

The printed message equations integrate the controls out, ``Q_bar = Q + B H_hat^{-1} B^T``;
for ``H_hat = 1e-9 I`` that matrix is ~1e9 and ``I + Q_bar V_bar`` numerically singular. The
Riccati-form passes (:func:`~ocskills.control.aico.riccati_messages.backward_pass`,
:func:`~ocskills.control.aico.riccati_messages.forward_pass`) never form it.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
import pytest
from test_aico import lq_problem, rel, riccati_reference

from ocskills.control.aico import gaussian_messages as gm
from ocskills.control.aico import riccati_messages as rm
from ocskills.control.aico.driver import aico, proximal_prior
from ocskills.control.costs.quadratic_cost import QuadraticCost
from ocskills.control.dynamics.linear_dynamics import LinearDynamics
from ocskills.core.exceptions import ConfigError, DivergenceError


def small_control_problem(seed: int, unstable: bool, H: float = 1e-9) -> tuple[
        LinearDynamics, QuadraticCost, np.ndarray]:
    dyn, cost, x0 = lq_problem(seed, unstable)
    return dyn, QuadraticCost(cost.Q, H * np.eye(2), cost.horizon, x_ref=cost.x_ref), x0


def lq_messages(dyn: LinearDynamics, cost: QuadraticCost) -> dict[str, Any]:
    T, n, m = cost.horizon, dyn.n_x, dyn.n_u
    qm = cost.quadratize(np.zeros((T + 1, n)), np.zeros((T, m)))
    R, r = gm.task_message(np.asarray(qm.lxx), np.asarray(qm.lx), np.zeros((T + 1, n)))
    H, h = gm.task_message(np.asarray(qm.luu), np.asarray(qm.lu), np.zeros((T, m)))
    return {"A": np.broadcast_to(dyn.A, (T, n, n)), "a": np.broadcast_to(dyn.c, (T, n)),
            "B": np.broadcast_to(dyn.B, (T, n, m)), "R": R, "r": r, "H": H, "h": h}


# -- AICO equals Riccati at H = 1e-9 I --------------------------------------------------------


@pytest.mark.parametrize("unstable", [False, True])
@pytest.mark.parametrize("beliefs", [False, True])
def test_tiny_control_cost_lq_reproduces_riccati(unstable: bool, beliefs: bool) -> None:
    """H = 1e-9 I: gains, trajectory and cost equal time-varying LQR within 1e-6 relative."""
    dyn, cost, x0 = small_control_problem(3 if unstable else 4, unstable)
    T = cost.horizon
    ref = riccati_reference(dyn, cost.quadratize(np.zeros((T + 1, 4)), np.zeros((T, 2))), x0, T)
    plan = aico(dyn, cost, x0, process_noise=0.0, compute_beliefs=beliefs)
    assert plan.converged and plan.iterations == 2
    assert rel(plan.K, ref.K) < 1e-6
    assert rel(plan.k, ref.k) < 1e-6
    assert rel(plan.x, ref.x) < 1e-6
    assert rel(plan.u, ref.u) < 1e-6
    assert abs(plan.cost - ref.cost) < 1e-6 * abs(ref.cost)
    if beliefs:  # forward messages stay finite and the beliefs are proper Gaussians
        sweep = plan.info.sweep
        assert sweep is not None and sweep.S is not None  # kept with compute_beliefs
        assert sweep.belief_mean is not None and sweep.belief_cov is not None
        assert np.all(np.isfinite(sweep.S)) and np.all(np.isfinite(sweep.belief_mean))
        assert np.all(np.linalg.eigvalsh(sweep.belief_cov) > 0)


def test_printed_q_bar_form_loses_accuracy_at_tiny_control_cost() -> None:
    """The motivation (this test can fail): the Q_bar form misses Riccati's gains by > 1e-5.

    Same problem as above (unstable, H = 1e-9 I); the Riccati form meets 1e-6 there.
    """
    dyn, cost, x0 = small_control_problem(3, True)
    T = cost.horizon
    ref = riccati_reference(dyn, cost.quadratize(np.zeros((T + 1, 4)), np.zeros((T, 2))), x0, T)
    d = lq_messages(dyn, cost)
    Q = np.zeros((T, 4, 4))
    tr = gm.integrated_transition(d["A"], d["a"], d["B"], d["H"], d["h"], Q)
    v, V = gm.backward_messages(d["r"], d["R"], d["A"], tr.a_hat, tr.Q_bar)
    old = gm.feedback_controller(v[1:], V[1:], d["r"][1:], d["R"][1:], d["A"], d["a"], d["B"],
                                 d["H"], d["h"], Q)
    _, _, new = rm.backward_pass(d["r"], d["R"], d["A"], d["a"], d["B"], d["H"], d["h"], Q)
    assert rel(old.O, ref.K) > 1e-5
    assert rel(new.O, ref.K) < 1e-6


# -- Riccati-form passes equal the printed (corrected) recursions where those are accurate ----


def random_messages(seed: int, T: int, noise: float, mixed: bool = False) -> dict[str, Any]:
    """Random messages; ``mixed``: ``Q_t = 0`` at every other step (the kernels' Q = 0 branch)."""
    rng = np.random.default_rng(seed)
    n, m = 4, 2
    on = (np.arange(T) % 2 == 0) if mixed else np.ones(T, dtype=bool)
    L = rng.standard_normal((T + 1, n, n))
    R = 0.5 * gm._sym(np.einsum("tij,tkj->tik", L, L) / n)
    R[T // 2] *= 1e4  # a via-point-like precision
    G = rng.standard_normal((T, m, m))
    return {"A": np.eye(n) + 0.2 * rng.standard_normal((T, n, n)),
            "a": rng.standard_normal((T, n)), "B": rng.standard_normal((T, n, m)),
            "R": R, "r": rng.standard_normal((T + 1, n)),
            "H": np.einsum("tij,tkj->tik", G, G) / m + 0.5 * np.eye(m),
            "h": rng.standard_normal((T, m)),
            "Q": noise * np.eye(n) * on[:, None, None], "x0": rng.standard_normal(n)}


@pytest.mark.parametrize("compiled", [True, False])
@pytest.mark.parametrize(("noise", "mixed"), [(0.0, False), (1e-2, False), (1e-2, True)])
def test_backward_pass_equals_backward_messages_and_controller(noise: float, mixed: bool,
                                                               compiled: bool) -> None:
    """Well-conditioned H: Riccati form = eqs. (8.22)-(8.26) as implemented; 1e-10 relative.

    Both the numba kernel and the numpy reference loop; seed 7.
    """
    d = random_messages(7, 30, noise, mixed)
    tr = gm.integrated_transition(d["A"], d["a"], d["B"], d["H"], d["h"], d["Q"])
    v_ref, V_ref = gm.backward_messages(d["r"], d["R"], d["A"], tr.a_hat, tr.Q_bar)
    c_ref = gm.feedback_controller(v_ref[1:], V_ref[1:], d["r"][1:], d["R"][1:], d["A"],
                                   d["a"], d["B"], d["H"], d["h"], d["Q"])
    v, V, ctrl = rm.backward_pass(d["r"], d["R"], d["A"], d["a"], d["B"], d["H"], d["h"],
                                  d["Q"], compiled)
    assert rel(v, v_ref) < 1e-10 and rel(V, V_ref) < 1e-10
    assert rel(ctrl.o, c_ref.o) < 1e-10 and rel(ctrl.O, c_ref.O) < 1e-10
    assert rel(ctrl.M, c_ref.M) < 1e-10
    np.testing.assert_array_equal(V, np.swapaxes(V, 1, 2))  # exactly symmetric
    assert np.all(np.linalg.eigvalsh(V) > -1e-9 * np.abs(V).max())  # PSD (Joseph form)


@pytest.mark.parametrize("compiled", [True, False])
@pytest.mark.parametrize(("noise", "mixed"), [(0.0, False), (1e-2, False), (1e-2, True)])
def test_forward_pass_equals_forward_messages(noise: float, mixed: bool, compiled: bool) -> None:
    """Well-conditioned H, S_0 = 10 I: two-stage form = eqs. (8.19)-(8.21); 1e-10 relative.

    Both the numba kernel and the numpy reference loop; seed 8.
    """
    d = random_messages(8, 30, noise, mixed)
    tr = gm.integrated_transition(d["A"], d["a"], d["B"], d["H"], d["h"], d["Q"])
    A_inv = gm.invert_transition(d["A"])
    S0 = 10.0 * np.eye(4)
    s_ref, S_ref = gm.forward_messages(S0 @ d["x0"], S0, d["r"], d["R"], A_inv, tr.a_hat,
                                       tr.Q_bar)
    s, S = rm.forward_pass(S0 @ d["x0"], S0, d["r"], d["R"], A_inv, d["a"], d["B"], d["H"],
                           d["h"], d["Q"], compiled)
    assert rel(s, s_ref) < 1e-10 and rel(S, S_ref) < 1e-10
    np.testing.assert_array_equal(S, np.swapaxes(S, 1, 2))


def test_forward_pass_is_the_moment_form_propagation_at_small_control_cost() -> None:
    """S_t^{-1} = A S_bar^{-1} A^T + Q + B H^{-1} B^T with H = 1e-4 I, checked in moment form.

    The covariance recursion is evaluated directly (well defined for S_0 = I) and compared in
    precision form; 1e-8 relative to the largest entry. (For much smaller H the reference's
    own inversion of the ill-conditioned covariance limits the check, not the forward pass.)
    """
    d = random_messages(9, 10, 1e-3)
    T, n = d["a"].shape
    c = 1e4  # H^{-1}
    H = np.broadcast_to(np.eye(2) / c, (T, 2, 2))
    s, S = rm.forward_pass(d["x0"], np.eye(n), d["r"], d["R"], gm.invert_transition(d["A"]),
                           d["a"], d["B"], H, d["h"], d["Q"])
    for t in range(1, T + 1):
        A, B = d["A"][t - 1], d["B"][t - 1]
        cov_bar = np.linalg.inv(S[t - 1] + d["R"][t - 1])
        cov = A @ cov_bar @ A.T + d["Q"][t - 1] + c * B @ B.T
        mean = A @ cov_bar @ (s[t - 1] + d["r"][t - 1]) + d["a"][t - 1] + c * B @ d["h"][t - 1]
        P = np.linalg.inv(cov)
        assert rel(S[t], P) < 1e-8
        assert rel(s[t], P @ mean) < 1e-8


# -- divergence guard (Levenberg-Marquardt on the controls) ------------------------------------


def test_proximal_prior_adds_lambda_u_minus_u_hat_squared() -> None:
    """u^T H' u - 2 h'^T u - (u^T H u - 2 h^T u) = lam |u - u_hat|^2 - lam |u_hat|^2; 1e-12."""
    rng = np.random.default_rng(1)
    H, h, U = np.eye(2)[None] * 2.0, rng.standard_normal((1, 2)), rng.standard_normal((1, 2))
    H2, h2 = proximal_prior(H, h, U, 0.3)
    u = rng.standard_normal(2)
    diff = (u @ H2[0] @ u - 2 * h2[0] @ u) - (u @ H[0] @ u - 2 * h[0] @ u)
    assert abs(diff - 0.3 * (np.sum((u - U[0]) ** 2) - np.sum(U[0] ** 2))) < 1e-12


@pytest.mark.parametrize("guard", ["on_failure", "always"])
def test_guard_keeps_the_riccati_optimum(guard: Literal["on_failure", "always"]) -> None:
    """The proximal term vanishes at a fixed point: the guarded plan is still LQR (1e-6)."""
    dyn, cost, x0 = small_control_problem(3, True, H=1e-3)
    T = cost.horizon
    ref = riccati_reference(dyn, cost.quadratize(np.zeros((T + 1, 4)), np.zeros((T, 2))), x0, T)
    plain = aico(dyn, cost, x0, process_noise=0.0)
    plan = aico(dyn, cost, x0, process_noise=0.0, guard=guard,
                max_iter=200, tol=1e-12)
    assert plan.converged
    assert rel(plan.u, ref.u) < 1e-6 and rel(plan.x, ref.x) < 1e-6
    assert abs(plan.cost - ref.cost) < 1e-6 * abs(ref.cost)
    if guard == "on_failure":  # nothing failed: the same iterates as without the guard
        assert not plan.info.guard.restarted
        np.testing.assert_array_equal(plan.K, plain.K)
        assert plan.cost_history == plain.cost_history[:len(plan.cost_history)]
    else:
        assert np.all(np.diff(plan.cost_history[1:]) <= 0)  # accepted sweeps never increase L


class NanDynamics(LinearDynamics):
    def step(self, x: Any, u: Any) -> np.ndarray:
        out = super().step(x, u)
        return np.where(np.abs(out) > 2.0, np.nan, out)


def test_guard_recovers_a_diverging_iteration() -> None:
    """Plain AICO overshoots into the NaN region (|x| > 2); the guard's damped sweeps do not."""
    dyn = NanDynamics(np.array([[1.0, 0.1], [0.0, 1.0]]), np.array([[0.0], [0.1]]))
    cost = QuadraticCost(np.eye(2), 1e-3 * np.eye(1), 10, x_ref=np.array([5.0, 0.0]))
    with pytest.raises(DivergenceError,
                       match=r"AICO iteration diverged: the simulated state at step 1 is"):
        aico(dyn, cost, np.zeros(2), simulate="nonlinear")
    plan = aico(dyn, cost, np.zeros(2), simulate="nonlinear", guard="on_failure")
    g = plan.info.guard
    assert g.restarted and g.rejected >= 1
    assert g.reason is not None and "DivergenceError" in g.reason
    assert np.all(np.isfinite(plan.x)) and np.abs(plan.x).max() <= 2.0
    assert plan.info.dynamics_defect < 1e-12  # a real trajectory of the (nonlinear) model
    assert np.all(np.diff(plan.cost_history[1:]) <= 0)


def test_guard_gives_up_on_a_hopeless_problem() -> None:
    """Unstable system, prohibitively expensive control: no damping helps, DivergenceError."""
    dyn = LinearDynamics(5.0 * np.eye(2), np.array([[1.0], [0.0]]))
    cost = QuadraticCost(1e-12 * np.eye(2), 1e12 * np.eye(1), 30)
    with pytest.raises(DivergenceError, match="Levenberg-Marquardt"):
        aico(dyn, cost, np.ones(2), guard="on_failure")


def test_guard_options_are_checked() -> None:
    dyn, cost, x0 = lq_problem(1, False, T=5)
    with pytest.raises(ConfigError, match="guard"):
        aico(dyn, cost, x0, guard="sometimes")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="proximal_weight"):
        aico(dyn, cost, x0, guard="always", proximal_weight=0.0)


@pytest.mark.parametrize("compiled", [True, False])
def test_passes_use_the_symmetric_part_of_r_and_h(compiled: bool) -> None:
    """``x^T R x`` and ``u^T H u`` see only the symmetric parts: adding antisymmetric ``K`` to
    ``R_t`` and ``H_hat_t`` changes no message (seeds 10, 11; 1e-12 relative: the symmetric
    part is formed in floating point)."""
    d = random_messages(10, 12, 1e-2)
    rng = np.random.default_rng(11)
    KR, KH = rng.standard_normal(d["R"].shape), rng.standard_normal(d["H"].shape)
    R2, H2 = d["R"] + KR - np.swapaxes(KR, 1, 2), d["H"] + KH - np.swapaxes(KH, 1, 2)
    args = (d["A"], d["a"], d["B"])
    v, V, c = rm.backward_pass(d["r"], d["R"], *args, d["H"], d["h"], d["Q"], compiled)
    v2, V2, c2 = rm.backward_pass(d["r"], R2, *args, H2, d["h"], d["Q"], compiled)
    assert rel(v2, v) < 1e-12 and rel(V2, V) < 1e-12 and rel(c2.O, c.O) < 1e-12
    assert rel(c2.o, c.o) < 1e-12 and rel(c2.M, c.M) < 1e-12
    A_inv, S0 = gm.invert_transition(d["A"]), 10.0 * np.eye(4)
    KS = rng.standard_normal((4, 4))
    s, S = rm.forward_pass(S0 @ d["x0"], S0, d["r"], d["R"], A_inv, d["a"], d["B"], d["H"],
                           d["h"], d["Q"], compiled)
    s2, S2 = rm.forward_pass(S0 @ d["x0"], S0 + KS - KS.T, d["r"], R2, A_inv, d["a"], d["B"],
                             H2, d["h"], d["Q"], compiled)
    assert rel(s2, s) < 1e-12 and rel(S2, S) < 1e-12


@pytest.mark.parametrize("compiled", [True, False])
def test_backward_pass_with_unit_entry_noise(compiled: bool) -> None:
    """``Q_t`` = the all-ones matrix (PSD, rank 1; every entry exactly 1): still the printed
    recursion (8.22)-(8.26); seed 7, 1e-10 relative. Guards the ``Q_t != 0`` step mask."""
    d = random_messages(7, 8, 0.0)
    Q = np.ones((8, 4, 4))
    tr = gm.integrated_transition(d["A"], d["a"], d["B"], d["H"], d["h"], Q)
    v_ref, V_ref = gm.backward_messages(d["r"], d["R"], d["A"], tr.a_hat, tr.Q_bar)
    c_ref = gm.feedback_controller(v_ref[1:], V_ref[1:], d["r"][1:], d["R"][1:], d["A"],
                                   d["a"], d["B"], d["H"], d["h"], Q)
    v, V, ctrl = rm.backward_pass(d["r"], d["R"], d["A"], d["a"], d["B"], d["H"], d["h"], Q,
                                  compiled)
    assert rel(v, v_ref) < 1e-10 and rel(V, V_ref) < 1e-10
    assert rel(ctrl.o, c_ref.o) < 1e-10 and rel(ctrl.O, c_ref.O) < 1e-10
