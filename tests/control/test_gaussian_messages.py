"""AICO message updates against brute-force Gaussian computations (ch. 8 appendix).

Every update is compared with the same quantity computed independently: a joint Gaussian in
canonical form over the variables involved, marginalised by a Schur complement, or moment-form
propagation. Tolerance: 1e-9 relative (max-norm) unless stated.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from ocskills.control.aico import gaussian_messages as gm
from ocskills.core.exceptions import SolverError

RTOL = 1e-9


def rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


def spd(rng: np.random.Generator, n: int, lo: float = 0.1) -> np.ndarray:
    G = rng.standard_normal((n, n))
    return G @ G.T / n + lo * np.eye(n)


def psd_singular(rng: np.random.Generator, n: int, rank: int) -> np.ndarray:
    G = rng.standard_normal((n, rank))
    return G @ G.T


def problem(seed: int, n: int = 4, m: int = 2) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {
        "A": np.eye(n) + 0.3 * rng.standard_normal((n, n)),
        "a": rng.standard_normal(n),
        "B": rng.standard_normal((n, m)),
        "H": spd(rng, m),
        "h": rng.standard_normal(m),
        "Q": spd(rng, n, 0.05),
        "S": spd(rng, n),
        "s": rng.standard_normal(n),
        "R": psd_singular(rng, n, 2),
        "r": rng.standard_normal(n),
        "V": psd_singular(rng, n, 3),
        "v": rng.standard_normal(n),
    }


def marginal_canonical(
    Lam: np.ndarray, eta: np.ndarray, keep: slice, drop: slice
) -> tuple[np.ndarray, np.ndarray]:
    """Integrate the ``drop`` block out of ``N[z | eta, Lam]`` (Schur complement)."""
    Lkk, Lkd, Ldd = Lam[keep, keep], Lam[keep, drop], Lam[drop, drop]
    P = Lkk - Lkd @ np.linalg.solve(Ldd, Lkd.T)
    p = eta[keep] - Lkd @ np.linalg.solve(Ldd, eta[drop])
    return p, P


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_integrated_transition_is_the_marginal_of_u_and_x_next(seed: int) -> None:
    d = problem(seed)
    n, m = d["B"].shape
    x = np.random.default_rng(seed + 10).standard_normal(n)
    mu = d["A"] @ x + d["a"]
    Qi = np.linalg.inv(d["Q"])
    # joint N[(u, x') | eta, Lam] of N(x' | mu + B u, Q) N[u | h, H]
    Lam = np.block([[d["H"] + d["B"].T @ Qi @ d["B"], -d["B"].T @ Qi], [-Qi @ d["B"], Qi]])
    eta = np.concatenate([d["h"] - d["B"].T @ Qi @ mu, Qi @ mu])
    cov = np.linalg.inv(Lam)
    mean = cov @ eta
    tr = gm.integrated_transition(d["A"], d["a"], d["B"], d["H"], d["h"], d["Q"])
    assert rel(d["A"] @ x + tr.a_hat, mean[m:]) < RTOL
    assert rel(tr.Q_bar, cov[m:, m:]) < RTOL


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_forward_update_matches_moment_form_propagation(seed: int) -> None:
    d = problem(seed)
    tr = gm.integrated_transition(d["A"], d["a"], d["B"], d["H"], d["h"], d["Q"])
    s_t, S_t = gm.forward_update(d["s"], d["S"], d["r"], d["R"], np.linalg.inv(d["A"]),
                                 tr.a_hat, tr.Q_bar)
    # brute force: alpha_{t-1} phi_{t-1} in moment form, pushed through N(A x + a_hat, Q_bar)
    P = np.linalg.inv(d["S"] + d["R"])
    m = P @ (d["s"] + d["r"])
    cov = d["A"] @ P @ d["A"].T + tr.Q_bar
    mean = d["A"] @ m + tr.a_hat
    assert rel(S_t, np.linalg.inv(cov)) < RTOL
    assert rel(s_t, np.linalg.solve(cov, mean)) < RTOL


@pytest.mark.parametrize("seed", [0, 1])
def test_forward_update_equals_corrected_printed_equations(seed: int) -> None:
    """Eqs. (8.19)-(8.21) with S_bar and A^T Q_bar^-1 A; the literal (8.21) is different."""
    d = problem(seed)
    tr = gm.integrated_transition(d["A"], d["a"], d["B"], d["H"], d["h"], d["Q"])
    Ai = np.linalg.inv(d["A"])
    Qbi = np.linalg.inv(tr.Q_bar)
    Sb, sb = d["S"] + d["R"], d["s"] + d["r"]
    Ks = Ai.T @ Sb @ np.linalg.inv(Sb + d["A"].T @ Qbi @ d["A"])  # corrected (8.21)
    S_printed = (Ai.T - Ks) @ Sb @ Ai  # (8.19)
    s_printed = (Ai.T - Ks) @ (sb + Sb @ Ai @ tr.a_hat)  # (8.20), a_hat counted once
    s_t, S_t = gm.forward_update(d["s"], d["S"], d["r"], d["R"], Ai, tr.a_hat, tr.Q_bar)
    assert rel(S_t, S_printed) < RTOL
    assert rel(s_t, s_printed) < RTOL
    Ks_literal = Ai.T @ Sb @ np.linalg.inv(Sb + Ai.T @ Qbi @ Ai)  # as printed in (8.21)
    assert rel((Ai.T - Ks_literal) @ Sb @ Ai, S_t) > 1e-3  # the printed form is not the rule


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_backward_update_is_the_schur_marginal(seed: int) -> None:
    d = problem(seed)
    n = d["A"].shape[0]
    tr = gm.integrated_transition(d["A"], d["a"], d["B"], d["H"], d["h"], d["Q"])
    Vb, vb = d["V"] + d["R"], d["v"] + d["r"]
    Qi = np.linalg.inv(tr.Q_bar)
    A = d["A"]
    # joint over (x, x'): N(x' | A x + a_hat, Q_bar) N[x' | v_bar, V_bar]
    Lam = np.block([[A.T @ Qi @ A, -A.T @ Qi], [-Qi @ A, Qi + Vb]])
    eta = np.concatenate([-A.T @ Qi @ tr.a_hat, Qi @ tr.a_hat + vb])
    v_bf, V_bf = marginal_canonical(Lam, eta, slice(0, n), slice(n, 2 * n))
    v, V = gm.backward_update(d["v"], d["V"], d["r"], d["R"], A, tr.a_hat, tr.Q_bar)
    assert rel(V, V_bf) < RTOL
    assert rel(v, v_bf) < RTOL
    # the printed (8.22)-(8.24) with a_hat counted once give the same numbers
    Kv = A.T @ Vb @ np.linalg.inv(Vb + Qi)
    assert rel((A.T - Kv) @ Vb @ A, V) < RTOL
    assert rel((A.T - Kv) @ (vb - Vb @ tr.a_hat), v) < RTOL
    # the literal (8.23) counts B H_hat^-1 h twice and misses the brute force when h != 0
    twice = tr.a_hat + d["B"] @ np.linalg.solve(d["H"], d["h"])
    assert rel((A.T - Kv) @ (vb - Vb @ twice), v_bf) > 1e-3


def test_backward_update_with_zero_noise_is_a_riccati_step() -> None:
    """Q = 0: V_t = A^T (P - P B (H + B^T P B)^-1 B^T P) A with P = V_bar_{t+1}."""
    d = problem(3)
    n = d["A"].shape[0]
    tr = gm.integrated_transition(d["A"], d["a"], d["B"], d["H"], np.zeros(2), np.zeros((n, n)))
    _, V = gm.backward_update(np.zeros(n), d["V"], np.zeros(n), d["R"], d["A"], tr.a_hat,
                              tr.Q_bar)
    P, B, H = d["V"] + d["R"], d["B"], d["H"]
    ric = d["A"].T @ (P - P @ B @ np.linalg.solve(H + B.T @ P @ B, B.T @ P)) @ d["A"]
    assert rel(V, ric) < RTOL


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_controller_is_the_conditional_of_u_given_x(seed: int) -> None:
    d = problem(seed)
    n, m = d["B"].shape
    A, B, a, Q = d["A"], d["B"], d["a"], d["Q"]
    Vb, vb = d["V"] + d["R"], d["v"] + d["r"]
    Qi = np.linalg.inv(Q)
    # joint over (x, u, x'): N[u | h, H] N(x' | A x + a + B u, Q) N[x' | v_bar, V_bar]
    G = np.hstack([A, B])  # x' mean = G (x, u) + a
    Lam = np.zeros((2 * n + m, 2 * n + m))
    Lam[: n + m, : n + m] = G.T @ Qi @ G
    Lam[n:n + m, n:n + m] += d["H"]
    Lam[: n + m, n + m:] = -G.T @ Qi
    Lam[n + m:, : n + m] = -Qi @ G
    Lam[n + m:, n + m:] = Qi + Vb
    eta = np.concatenate([-A.T @ Qi @ a, d["h"] - B.T @ Qi @ a, Qi @ a + vb])
    p, P = marginal_canonical(Lam, eta, slice(0, n + m), slice(n + m, 2 * n + m))
    Puu, Pux = P[n:, n:], P[n:, :n]
    O_bf = -np.linalg.solve(Puu, Pux)
    o_bf = np.linalg.solve(Puu, p[n:])
    ctrl = gm.feedback_controller(d["v"], d["V"], d["r"], d["R"], A, a, B, d["H"], d["h"], Q)
    assert rel(ctrl.O, O_bf) < RTOL
    assert rel(ctrl.o, o_bf) < RTOL
    assert rel(ctrl.M, Puu) < RTOL
    # the printed intermediate P(u|x) with a_hat instead of a counts h twice
    a_hat = a + B @ np.linalg.solve(d["H"], d["h"])
    wrong = gm.feedback_controller(d["v"], d["V"], d["r"], d["R"], A, a_hat, B, d["H"], d["h"], Q)
    assert rel(wrong.o, o_bf) > 1e-3


def test_controller_matches_printed_8_25_8_26() -> None:
    d = problem(4)
    A, B, a, Q = d["A"], d["B"], d["a"], d["Q"]
    Vb = d["V"] + d["R"] + np.eye(4)  # invertible, so the printed V_bar^-1 exists
    vb = d["v"] + d["r"]
    Vs = np.linalg.inv(Q + np.linalg.inv(Vb))
    M = B.T @ Vs @ B + d["H"]
    o = np.linalg.solve(M, B.T @ Vs @ np.linalg.solve(Vb, vb) - B.T @ Vs @ a + d["h"])
    O = -np.linalg.solve(M, B.T @ Vs @ A)  # noqa: E741 - the thesis' symbol
    ctrl = gm.feedback_controller(d["v"], d["V"] + np.eye(4), d["r"], d["R"], A, a, B, d["H"],
                                  d["h"], Q)
    assert rel(ctrl.o, o) < RTOL
    assert rel(ctrl.O, O) < RTOL


def test_batched_updates_equal_single_ones() -> None:
    ds = [problem(s) for s in range(3)]
    st = {k: np.stack([d[k] for d in ds]) for k in ds[0]}
    ctrl = gm.feedback_controller(st["v"], st["V"], st["r"], st["R"], st["A"], st["a"], st["B"],
                                  st["H"], st["h"], st["Q"])
    for i, d in enumerate(ds):
        one = gm.feedback_controller(d["v"], d["V"], d["r"], d["R"], d["A"], d["a"], d["B"],
                                     d["H"], d["h"], d["Q"])
        assert rel(ctrl.O[i], one.O) < 1e-12  # identical arithmetic up to round-off
        assert rel(ctrl.o[i], one.o) < 1e-12


def test_belief_is_the_product_of_three_messages() -> None:
    d = problem(5)
    mean, cov = gm.belief(d["s"], d["S"], d["v"], d["V"], d["r"], d["R"])
    # moment-form product of alpha and (beta phi) as two Gaussians
    Ca, ma = np.linalg.inv(d["S"]), np.linalg.solve(d["S"], d["s"])
    Pb = d["V"] + d["R"] + 0.0
    C = np.linalg.inv(np.linalg.inv(Ca) + Pb)
    m = C @ (np.linalg.solve(Ca, ma) + d["v"] + d["r"])
    assert rel(cov, C) < RTOL
    assert rel(mean, m) < RTOL


def test_task_message_reproduces_the_cost_up_to_a_constant() -> None:
    rng = np.random.default_rng(6)
    n = 3
    lxx, lx, xh = spd(rng, n), rng.standard_normal(n), rng.standard_normal(n)
    R, r = gm.task_message(lxx, lx, xh)

    def taylor(x: np.ndarray) -> float:
        dx = x - xh
        return float(lx @ dx + 0.5 * dx @ lxx @ dx)

    def thesis(x: np.ndarray) -> float:
        return float(x @ R @ x - 2 * r @ x)

    x1, x2 = rng.standard_normal(n), rng.standard_normal(n)
    assert abs((taylor(x1) - taylor(x2)) - (thesis(x1) - thesis(x2))) < 1e-12 * 10


def test_control_prior_is_the_expansion_of_the_penalised_cost() -> None:
    """eq. (8.17): H_hat and h of u^T H u - 2 h^T u + sum_active w (u - bound)^2."""
    rng = np.random.default_rng(7)
    m = 4
    H, h = spd(rng, m), rng.standard_normal(m)
    u_min, u_max = -np.ones(m), np.array([1.0, 1.0, np.inf, 1.0])
    u = np.array([1.5, -2.0, 5.0, 0.3])  # upper active, lower active, unbounded, inside
    w = 50.0
    prior = gm.control_prior(H, h, u, u_min, u_max, w)
    assert prior.upper_active.tolist() == [True, False, False, False]
    assert prior.lower_active.tolist() == [False, True, False, False]

    def cost(x: np.ndarray) -> float:
        return float(x @ H @ x - 2 * h @ x + w * (x[0] - 1.0) ** 2 + w * (x[1] + 1.0) ** 2)

    # exact quadratic: Hessian / 2 and -gradient(0) / 2 by central differences (step 1)
    E = np.eye(m)
    hess = np.array([[cost(E[i] + E[j]) - cost(E[i] - E[j]) - cost(-E[i] + E[j])
                      + cost(-E[i] - E[j]) for j in range(m)] for i in range(m)]) / 4.0
    grad0 = np.array([(cost(E[i]) - cost(-E[i])) / 2.0 for i in range(m)])
    assert rel(prior.H_hat, hess / 2) < 1e-12
    assert rel(prior.h, -grad0 / 2) < 1e-12


def test_state_limit_message_and_penalty() -> None:
    R, r = np.eye(2), np.zeros(2)
    x = np.array([2.0, -3.0])
    R2, r2 = gm.state_limit_message(R, r, x, np.array([-1.0, -1.0]), np.array([1.0, np.inf]),
                                    10.0)
    assert np.allclose(R2, np.diag([11.0, 11.0]), rtol=0, atol=1e-15)
    assert np.allclose(r2, [10.0, -10.0], rtol=0, atol=1e-15)
    pen = gm.limit_penalty(x, np.array([-1.0, -1.0]), np.array([1.0, np.inf]), 10.0)
    assert pen == pytest.approx(10.0 * 1.0 + 10.0 * 4.0, rel=1e-15)


def test_singular_transition_raises_solver_error() -> None:
    A = np.array([[1.0, 0.0], [0.0, 0.0]])
    with pytest.raises(SolverError, match="invertible A_t"):
        gm.invert_transition(A)
    with pytest.raises(SolverError, match="invertible A_t"):
        gm.invert_transition(np.stack([np.eye(2), A]))


def test_singular_control_precision_raises_solver_error() -> None:
    with pytest.raises(SolverError, match="H_hat"):
        gm.integrated_transition(np.eye(2), np.zeros(2), np.ones((2, 1)), np.zeros((1, 1)),
                                 np.zeros(1), np.eye(2))


def test_two_leading_batch_axes_equal_single_ones() -> None:
    """Stacks over ``(2, 2)`` leading axes (the ``...`` of every update) equal single calls.

    Seeds 0-3; 1e-12 relative (the same arithmetic, batched LAPACK against single calls).
    """
    ds = [problem(s) for s in range(4)]
    st = {k: np.stack([d[k] for d in ds]).reshape(2, 2, *ds[0][k].shape) for k in ds[0]}

    def updates(d: dict[str, np.ndarray]) -> list[np.ndarray]:
        tr = gm.integrated_transition(d["A"], d["a"], d["B"], d["H"], d["h"], d["Q"])
        ctrl = gm.feedback_controller(d["v"], d["V"], d["r"], d["R"], d["A"], d["a"], d["B"],
                                      d["H"], d["h"], d["Q"])
        back = gm.backward_update(d["v"], d["V"], d["r"], d["R"], d["A"], tr.a_hat, tr.Q_bar)
        fwd = gm.forward_update(d["s"], d["S"], d["r"], d["R"], np.linalg.inv(d["A"]),
                                tr.a_hat, tr.Q_bar)
        bel = gm.belief(d["s"], d["S"], d["v"], d["V"], d["r"], d["R"])
        return [*tr, *ctrl, *back, *fwd, *bel]

    batched = updates(st)
    for i, d in enumerate(ds):
        for got, one in zip(batched, updates(d), strict=True):
            assert rel(got.reshape(4, *one.shape)[i], one) < 1e-12


def test_invert_transition_condition_boundary_and_index() -> None:
    """``cond(A_t) <= MAX_CONDITION`` is accepted; the message names the first bad index."""
    at_bound = np.diag([1.0, 1.0 / gm.MAX_CONDITION])  # condition number 1e12 exactly
    assert np.linalg.cond(at_bound) == gm.MAX_CONDITION
    np.testing.assert_allclose(gm.invert_transition(at_bound), np.diag([1.0, 1e12]), rtol=1e-15)
    stack = np.stack([[np.eye(2), np.eye(2)], [np.diag([1.0, 0.9e-12]), np.diag([1.0, 0.0])]])
    with pytest.raises(SolverError, match="^" + re.escape(
            "AICO forward message needs an invertible A_t; A at index [1, 0] has condition "
            "number 1.11e+12 > 1e+12 (disable the beliefs with compute_beliefs=False to plan "
            "without them)") + "$"):
        gm.invert_transition(stack)
    with pytest.raises(SolverError, match=re.escape("A at index [0] has condition number inf")):
        gm.invert_transition(np.zeros((2, 2)))


def test_limit_terms_on_stacks_with_per_entry_weights() -> None:
    """Batched over steps, weights per entry: the control prior and state-limit message add
    ``w_i`` where the entry is outside its bound, the penalty sums ``w_i (x_i - bound_i)^2``."""
    U = np.array([[2.0, 0.0], [0.0, -3.0]])  # step 0: u_0 above, step 1: u_1 below
    lo, hi, w = np.array([-1.0, -1.0]), np.array([1.0, 1.0]), np.array([10.0, 20.0])
    H, h = np.broadcast_to(np.eye(2), (2, 2, 2)), np.zeros((2, 2))
    prior = gm.control_prior(H, h, U, lo, hi, w)
    np.testing.assert_array_equal(prior.H_hat, [np.diag([11.0, 1.0]), np.diag([1.0, 21.0])])
    np.testing.assert_array_equal(prior.h, [[10.0, 0.0], [0.0, -20.0]])
    np.testing.assert_array_equal(prior.upper_active, [[True, False], [False, False]])
    np.testing.assert_array_equal(prior.lower_active, [[False, False], [False, True]])
    R2, r2 = gm.state_limit_message(np.zeros((2, 2, 2)), np.ones((2, 2)), U, lo, hi, w)
    np.testing.assert_array_equal(R2, [np.diag([10.0, 0.0]), np.diag([0.0, 20.0])])
    np.testing.assert_array_equal(r2, [[11.0, 1.0], [1.0, -19.0]])
    np.testing.assert_array_equal(gm.limit_penalty(U, lo, hi, w), [10.0, 80.0])
    np.testing.assert_array_equal(gm.limit_penalty(U[None], lo, hi, 1.0), [[1.0, 4.0]])
    small = gm.control_prior(H, h, U, lo, hi, 0.5)  # active flags do not depend on the weight
    np.testing.assert_array_equal(small.upper_active, prior.upper_active)
    np.testing.assert_array_equal(small.lower_active, prior.lower_active)
