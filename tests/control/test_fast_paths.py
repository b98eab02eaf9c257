"""Fast paths of the planners' hot loops equal the step-by-step protocol paths.

Compiled CasADi rollouts and linearization (:mod:`ocskills.control.dynamics.compiled_dynamics`,
used by
``linearize_trajectory``, ``rollout_open_loop``, ``forward_pass`` and AICO's nonlinear
simulation), AICO's closed-loop linear simulation and the inlined backward messages. The
reference ("slow") path is the same function called on a wrapper that hides the dynamics'
``step_function``, so only the protocol's ``step`` / ``jacobians`` are used. Tolerance 1e-12
relative unless stated (the paths differ only in the summation order of products).
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np
import pytest

from ocskills.control.aico import gaussian_messages as gm
from ocskills.control.aico.driver import aico
from ocskills.control.aico.rollout import BLOWUP, simulate_mode
from ocskills.control.costs.quadratic_cost import QuadraticCost
from ocskills.control.dynamics.compiled_dynamics import compiled_dynamics
from ocskills.control.dynamics.linear_dynamics import LinearDynamics
from ocskills.control.dynamics.linearize import linearize_trajectory
from ocskills.control.ilqg.driver import ILQGOptions, ilqg
from ocskills.control.ilqg.forward import forward_pass, rollout_open_loop
from ocskills.core.exceptions import DivergenceError
from ocskills.robots.catalog import robot_spec
from ocskills.symbolic.model import SymbolicModel
from ocskills.symbolic.ode import OdeDynamics

RTOL = 1e-12


def rel(a: np.ndarray, b: np.ndarray) -> float:
    """Max abs difference over max abs value; NaN patterns must agree."""
    a, b = np.asarray(a), np.asarray(b)
    np.testing.assert_array_equal(np.isnan(a), np.isnan(b))
    fin = np.isfinite(b)
    if not fin.any():
        return 0.0
    return float(np.abs(a[fin] - b[fin]).max() / max(np.abs(b[fin]).max(), 1e-300))


class ProtocolOnly:
    """The same dynamics seen through the Dynamics protocol only (no ``step_function``)."""

    def __init__(self, dyn: Any) -> None:
        self._dyn = dyn

    @property
    def n_x(self) -> int:
        return int(self._dyn.n_x)

    @property
    def n_u(self) -> int:
        return int(self._dyn.n_u)

    @property
    def dt(self) -> float:
        return float(self._dyn.dt)

    def step(self, x: Any, u: Any) -> np.ndarray:
        return np.asarray(self._dyn.step(x, u))

    def jacobians(self, x: Any, u: Any) -> tuple[np.ndarray, np.ndarray]:
        return self._dyn.jacobians(x, u)


def _linear_ode(x: ca.SX, u: ca.SX) -> ca.SX:
    A = ca.DM([[0.0, 1.0], [-2.0, -0.3]])
    B = ca.DM([[0.0], [1.0]])
    return ca.mtimes(A, x) + ca.mtimes(B, u) + ca.DM([0.1, -0.2])


def _system(name: str) -> tuple[OdeDynamics, float]:
    """(dynamics, control limit) of the three test systems."""
    if name == "linear":
        # Euler: structurally sparse A and B (the compiled outputs must be densified)
        return OdeDynamics(_linear_ode, 2, 1, 0.05, "euler", name="linear_ode"), 3.0
    dt, integ = (0.05, "rk4") if name == "pendulum" else (0.01, "semi_implicit_euler")
    dyn = SymbolicModel.from_spec(robot_spec(name)).discrete(dt, integ)
    return dyn, (4.0 if name == "pendulum" else 60.0)


SYSTEMS = ["pendulum", "balancer4", "linear"]


@pytest.fixture(scope="module", params=SYSTEMS)
def system(request: pytest.FixtureRequest) -> tuple[OdeDynamics, float]:
    return _system(request.param)


def _trajectory(dyn: OdeDynamics, T: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return rng.uniform(-0.5, 0.5, (T + 1, dyn.n_x)), rng.uniform(-1.0, 1.0, (T, dyn.n_u))


def _plan_gains(dyn: OdeDynamics, lim: float, T: int) -> tuple[np.ndarray, ...]:
    """A nominal trajectory and feedback gains from two iLQG iterations (stable closed loop)."""
    n_x, n_u = dyn.n_x, dyn.n_u
    cost = QuadraticCost(np.eye(n_x), 1e-3 * np.eye(n_u), T, x_ref=np.zeros(n_x))
    x0 = np.full(n_x, 0.3)
    plan = ilqg(ProtocolOnly(dyn), cost, x0, np.zeros((T, n_u)), -lim, lim,
                options=ILQGOptions(max_iter=2))
    k = np.random.default_rng(3).uniform(-1.0, 1.0, (T, n_u)) * lim
    return plan.x, plan.u, k, plan.K


def test_capability_detection() -> None:
    dyn, _ = _system("linear")
    assert compiled_dynamics(dyn) is compiled_dynamics(dyn) is not None  # cached
    assert compiled_dynamics(ProtocolOnly(dyn)) is None
    assert compiled_dynamics(LinearDynamics(np.eye(2), np.ones((2, 1)))) is None

    xm, um = ca.MX.sym("x", 2), ca.MX.sym("u", 1)

    class MxStep(ProtocolOnly):  # an MX step function is expanded to SX
        step_function = ca.Function("f", [xm, um], [xm + ca.vertcat(um, um)])

        def step(self, x: Any, u: Any) -> np.ndarray:
            return np.asarray(x) + np.concatenate([np.asarray(u)] * 2, axis=-1)

    class WrongInputs(ProtocolOnly):
        step_function = ca.Function("f", [xm], [2 * xm])

    class NotCasadi(ProtocolOnly):
        step_function = staticmethod(lambda x, u: x)

    assert compiled_dynamics(MxStep(dyn)) is not None
    assert compiled_dynamics(WrongInputs(dyn)) is None
    assert compiled_dynamics(NotCasadi(dyn)) is None


def test_linearization_fast_equals_protocol(system: tuple[OdeDynamics, float]) -> None:
    dyn, _ = system
    X, U = _trajectory(dyn, 40, 0)
    fast = linearize_trajectory(dyn, X, U)
    slow = linearize_trajectory(ProtocolOnly(dyn), X, U)
    for f, s in zip(fast, slow, strict=True):
        assert rel(f, s) < RTOL  # 1e-12 relative (identical SX graph: in fact bitwise)


def test_open_loop_rollout_fast_equals_protocol(system: tuple[OdeDynamics, float]) -> None:
    dyn, _ = system
    X, U = _trajectory(dyn, 60, 1)
    assert rel(rollout_open_loop(dyn, X[0], U), rollout_open_loop(ProtocolOnly(dyn), X[0], U)) \
        < RTOL  # 1e-12 relative


def test_forward_pass_fast_equals_protocol(system: tuple[OdeDynamics, float]) -> None:
    """All default step sizes at once and one at a time, with active control limits."""
    dyn, lim = system
    T = 60
    X, U, k, K = _plan_gains(dyn, lim, T)
    alphas = np.asarray(ILQGOptions().alphas)
    lo, hi = np.full(dyn.n_u, -lim), np.full(dyn.n_u, lim)
    Xf, Uf = forward_pass(dyn, X, U, k, K, alphas, lo, hi)
    Xs, Us = forward_pass(ProtocolOnly(dyn), X, U, k, K, alphas, lo, hi)
    assert np.any(np.abs(Uf) == lim)  # the limits are active somewhere
    assert rel(Xf, Xs) < RTOL and rel(Uf, Us) < RTOL  # 1e-12 relative
    X1, U1 = forward_pass(dyn, X, U, k, K, alphas[3:4], lo, hi)
    assert rel(X1[0], Xs[3]) < RTOL and rel(U1[0], Us[3]) < RTOL  # 1e-12 relative


def test_forward_pass_cuts_diverging_rollouts_like_the_protocol() -> None:
    """A huge feed-forward step diverges (state > max_state, then non-finite); a small one not.

    Same NaN pattern (rollout cut after its first bad state) and the same surviving values.
    """
    dyn = OdeDynamics(lambda x, u: ca.vertcat(x[1], x[0] ** 3 + u), 2, 1, 0.05, "euler",
                      name="cubic")
    T = 40
    X, U = np.zeros((T + 1, 2)), np.zeros((T, 1))
    k = np.full((T, 1), 50.0)
    K = np.zeros((T, 1, 2))
    inf = np.full(1, np.inf)
    for big in (0, 1):  # the diverging rollout first or second in the batch
        alphas = np.array([1.0, 1e-3]) if big == 0 else np.array([1e-3, 1.0])
        for max_state in (1e8, 30.0):
            Xf, Uf = forward_pass(dyn, X, U, k, K, alphas, -inf, inf, max_state)
            Xs, Us = forward_pass(ProtocolOnly(dyn), X, U, k, K, alphas, -inf, inf, max_state)
            assert np.isnan(Xf[big, -1]).all() and np.all(np.isfinite(Xf[1 - big]))
            assert rel(Xf, Xs) < RTOL and rel(Uf, Us) < RTOL  # identical NaN patterns, 1e-12


def test_non_finite_results_are_decided_by_the_protocol() -> None:
    """The fast paths fall back to ``step`` / ``jacobians``, which raise DivergenceError."""
    dyn = OdeDynamics(lambda x, u: x**2 + u, 1, 1, 1.0, "euler", name="blowup")
    U = np.zeros((20, 1))
    with pytest.raises(DivergenceError,
                       match=r"dynamics step produced non-finite states from finite inputs"):
        rollout_open_loop(dyn, np.array([2.0]), U)
    X = np.array([[1e300]] * 21)  # finite states whose step overflows
    with pytest.raises(DivergenceError,
                       match=r"dynamics step produced non-finite states from finite inputs"):
        linearize_trajectory(dyn, X, U)


def test_ilqg_plan_fast_equals_protocol() -> None:
    dyn, lim = _system("pendulum")
    T = 50
    cost = QuadraticCost(np.diag([1.0, 0.1]), 1e-2 * np.eye(1), T, x_ref=np.array([np.pi, 0]))
    opts = ILQGOptions(max_iter=5)
    fast = ilqg(dyn, cost, np.zeros(2), np.zeros((T, 1)), -lim, lim, options=opts)
    slow = ilqg(ProtocolOnly(dyn), cost, np.zeros(2), np.zeros((T, 1)), -lim, lim,
                options=opts)
    assert fast.iterations == slow.iterations
    assert rel(fast.x, slow.x) < 1e-10 and rel(fast.K, slow.K) < 1e-10  # 1e-10: 5 iterations
    assert abs(fast.cost - slow.cost) <= 1e-12 * abs(slow.cost)


@pytest.mark.parametrize("name", SYSTEMS)
def test_aico_nonlinear_simulation_fast_equals_protocol(name: str) -> None:
    dyn, lim = _system(name)
    T = 40
    n_x, n_u = dyn.n_x, dyn.n_u
    cost = QuadraticCost(np.eye(n_x), 1e-2 * np.eye(n_u), T, x_ref=np.zeros(n_x))
    x0 = np.full(n_x, 0.2)
    kw: dict[str, Any] = {"u_low": -lim, "u_high": lim, "max_iter": 3,
                          "simulate": "nonlinear", "compute_beliefs": False}
    fast = aico(dyn, cost, x0, **kw)
    slow = aico(ProtocolOnly(dyn), cost, x0, **kw)
    assert rel(fast.x, slow.x) < 1e-10 and rel(fast.u, slow.u) < 1e-10  # 1e-10: 3 sweeps
    assert abs(fast.cost - slow.cost) <= 1e-10 * abs(slow.cost)


def _simulate_reference(x0: np.ndarray, o: np.ndarray, O: np.ndarray, A: np.ndarray,  # noqa: E741
                        a: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The original per-step linear simulation: u_t = o_t + O_t x_t, x' = A x + a + B u."""
    T = o.shape[0]
    X = np.zeros((T + 1, x0.shape[0]))
    U = np.zeros_like(o)
    X[0] = x0
    for t in range(T):
        U[t] = o[t] + O[t] @ X[t]
        X[t + 1] = A[t] @ X[t] + a[t] + B[t] @ U[t]
    return X, U


def _closed_loop_problem(seed: int, T: int, gain: float) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    n, m = 4, 2
    A = np.eye(n) + 0.05 * rng.standard_normal((T, n, n))
    B = 0.1 * rng.standard_normal((T, n, m))
    a = 0.01 * rng.standard_normal((T, n))
    O = -gain * np.swapaxes(B, 1, 2)  # noqa: E741 - damping feedback
    o = rng.standard_normal((T, m))
    return rng.standard_normal(n), o, O, A, a, B


def test_aico_linear_simulation_equals_the_step_by_step_loop() -> None:
    x0, o, O, A, a, B = _closed_loop_problem(0, 200, 2.0)  # noqa: E741
    X, U = simulate_mode(LinearDynamics(np.eye(4), np.ones((4, 2))), x0, o, O, A, a, B,
                                 True)
    Xr, Ur = _simulate_reference(x0, o, O, A, a, B)
    assert rel(X, Xr) < RTOL and rel(U, Ur) < RTOL  # 1e-12 relative


def test_aico_linear_simulation_reports_the_first_diverging_step() -> None:
    x0, o, O, A, a, B = _closed_loop_problem(1, 400, 0.0)  # noqa: E741
    A = 3.0 * A  # grows by ~3 per step: exceeds 1e10 after ~21 steps, overflows later
    Xr, _ = _simulate_reference(x0, o, O, A, a, B)
    first = int(np.argmax(np.abs(Xr).max(axis=1) > BLOWUP))
    dyn = LinearDynamics(np.eye(4), np.ones((4, 2)))
    with pytest.raises(DivergenceError, match=f"at step {first} "):
        simulate_mode(dyn, x0, o, O, A, a, B, True)


@pytest.mark.parametrize("noise", [0.0, 1e-2])
def test_backward_messages_equal_the_per_step_updates(noise: float) -> None:
    rng = np.random.default_rng(5)
    T, n, m = 30, 4, 2
    A = np.eye(n) + 0.2 * rng.standard_normal((T, n, n))
    B = rng.standard_normal((T, n, m))
    L = rng.standard_normal((T + 1, n, n))
    R = np.einsum("tij,tkj->tik", L, L) / n
    R[T // 2] *= 1e4  # a via-point-like precision
    r = rng.standard_normal((T + 1, n))
    H = np.broadcast_to(np.eye(m), (T, m, m))
    h = rng.standard_normal((T, m))
    Q = np.broadcast_to(noise * np.eye(n), (T, n, n))
    tr = gm.integrated_transition(A, np.zeros((T, n)), B, H, h, Q)
    v_ref, V_ref = np.zeros((T + 1, n)), np.zeros((T + 1, n, n))
    for t in range(T - 1, -1, -1):
        v_ref[t], V_ref[t] = gm.backward_update(v_ref[t + 1], V_ref[t + 1], r[t + 1], R[t + 1],
                                                A[t], tr.a_hat[t], tr.Q_bar[t])
    v, V = gm.backward_messages(r, R, A, tr.a_hat, tr.Q_bar)
    assert rel(v, v_ref) < RTOL and rel(V, V_ref) < RTOL  # 1e-12 relative
    np.testing.assert_array_equal(V, np.swapaxes(V, 1, 2))  # exactly symmetric


def test_backward_messages_singular_system_raises_solver_error() -> None:
    from ocskills.core.exceptions import SolverError

    n = 2
    Q_bar = np.array([[[1.0, 0.0], [0.0, 0.0]]])
    R = np.zeros((2, n, n))
    R[1] = np.array([[-1.0, 0.0], [0.0, 0.0]])  # I + Q_bar V_bar singular
    with pytest.raises(SolverError,
                       match=r"AICO: I \+ Q_bar V_bar \(backward message\) is singular"):
        gm.backward_messages(np.zeros((2, n)), R, np.eye(n)[None], np.zeros((1, n)), Q_bar)


def _message_problem(seed: int, T: int, noise: float) -> dict[str, Any]:
    rng = np.random.default_rng(seed)
    n, m = 4, 2
    A = np.eye(n) + 0.2 * rng.standard_normal((T, n, n))
    B = rng.standard_normal((T, n, m))
    L = rng.standard_normal((T + 1, n, n))
    R = 0.5 * gm._sym(np.einsum("tij,tkj->tik", L, L) / n)
    R[T // 2] *= 1e4  # a via-point-like precision
    H = np.broadcast_to(np.eye(m), (T, m, m))
    h = rng.standard_normal((T, m))
    Q = np.broadcast_to(noise * np.eye(n), (T, n, n))
    tr = gm.integrated_transition(A, np.zeros((T, n)), B, H, h, Q)
    return {"A": A, "B": B, "R": R, "r": rng.standard_normal((T + 1, n)), "H": H, "h": h,
            "Q": Q, "a_hat": tr.a_hat, "Q_bar": tr.Q_bar, "x0": rng.standard_normal(n)}


@pytest.mark.parametrize("prior", [10.0, 1e10])
def test_forward_messages_equal_the_per_step_updates(prior: float) -> None:
    """Same operations up to the association of S_bar A^-1 a_hat (rounding); 1e-12 rel."""
    d = _message_problem(6, 30, 1e-2)
    T, n = d["a_hat"].shape
    A_inv = gm.invert_transition(d["A"])
    S0 = prior * np.eye(n)
    s_ref, S_ref = np.zeros((T + 1, n)), np.zeros((T + 1, n, n))
    s_ref[0], S_ref[0] = S0 @ d["x0"], S0
    for t in range(1, T + 1):
        s_ref[t], S_ref[t] = gm.forward_update(s_ref[t - 1], S_ref[t - 1], d["r"][t - 1],
                                               d["R"][t - 1], A_inv[t - 1], d["a_hat"][t - 1],
                                               d["Q_bar"][t - 1])
    s, S = gm.forward_messages(S0 @ d["x0"], S0, d["r"], d["R"], A_inv, d["a_hat"], d["Q_bar"])
    assert rel(s, s_ref) < RTOL and rel(S, S_ref) < RTOL  # 1e-12 relative
    np.testing.assert_array_equal(S, np.swapaxes(S, 1, 2))  # exactly symmetric


def test_message_sweep_beliefs_unchanged_by_the_inlined_recursions() -> None:
    """message_sweep (inlined loops) against the per-step message functions; 1e-12 rel."""
    from ocskills.control.aico.driver import message_sweep

    d = _message_problem(7, 25, 1e-3)
    T, n = d["a_hat"].shape
    a = np.zeros((T, n))
    sw = message_sweep(d["A"], a, d["B"], d["R"], d["r"], d["H"], d["h"], d["Q"], d["x0"])
    v, V = np.zeros((T + 1, n)), np.zeros((T + 1, n, n))
    for t in range(T - 1, -1, -1):
        v[t], V[t] = gm.backward_update(v[t + 1], V[t + 1], d["r"][t + 1], d["R"][t + 1],
                                        d["A"][t], d["a_hat"][t], d["Q_bar"][t])
    A_inv = gm.invert_transition(d["A"])
    s, S = np.zeros((T + 1, n)), np.zeros((T + 1, n, n))
    S[0] = 1e10 * np.eye(n)
    s[0] = S[0] @ d["x0"]
    for t in range(1, T + 1):
        s[t], S[t] = gm.forward_update(s[t - 1], S[t - 1], d["r"][t - 1], d["R"][t - 1],
                                       A_inv[t - 1], d["a_hat"][t - 1], d["Q_bar"][t - 1])
    mean, _ = gm.belief(s, S, v, V, d["r"], d["R"])
    ctrl = gm.feedback_controller(v[1:], V[1:], d["r"][1:], d["R"][1:], d["A"], a, d["B"],
                                  d["H"], d["h"], d["Q"])
    assert sw.belief_mean is not None and sw.S is not None and sw.s is not None
    for got, ref in ((sw.v, v), (sw.V, V), (sw.s, s), (sw.S, S), (sw.o, ctrl.o),
                     (sw.O, ctrl.O), (sw.belief_mean, mean)):
        assert rel(got, ref) < RTOL  # 1e-12 relative


def test_a_step_that_differs_from_its_function_gets_no_fast_path() -> None:
    """A subclass overriding ``step`` (here: extra damping) keeps the protocol semantics."""

    class Damped(OdeDynamics):
        def step(self, x: Any, u: Any) -> np.ndarray:
            return 0.9 * super().step(x, u)

    dyn = Damped(_linear_ode, 2, 1, 0.05, "euler", name="damped")
    assert compiled_dynamics(dyn) is None
    U = np.ones((10, 1))
    X = rollout_open_loop(dyn, np.zeros(2), U)
    np.testing.assert_allclose(X[1], dyn.step(np.zeros(2), U[0]), rtol=1e-15)  # the override


def test_compiled_rollouts_do_not_step_through_the_protocol() -> None:
    """With a compiled step, open- and closed-loop rollouts of finite inputs (also of one
    step) are one compiled call: ``dynamics.step`` is not called; the default ``max_state``
    1e8 cuts a protocol rollout just above it."""
    dyn = SymbolicModel.from_spec(robot_spec("pendulum")).discrete(0.05, "semi_implicit_euler")
    assert compiled_dynamics(dyn) is not None  # (checks step once)
    calls = []
    step = dyn.step

    def counted(x: Any, u: Any) -> Any:
        calls.append(1)
        return step(x, u)

    dyn.step = counted  # type: ignore[method-assign]
    x0 = np.array([0.3, 0.0])
    for T in (1, 5):
        U = np.full((T, 1), 0.2)
        X = rollout_open_loop(dyn, x0, U)
        lim = np.full(1, np.inf)
        forward_pass(dyn, X, U, np.ones((T, 1)), np.zeros((T, 1, 2)), np.array([1.0, 0.5]),
                     -lim, lim)
    assert calls == []
    line = LinearDynamics(np.eye(1), np.eye(1))
    Xl, Ul = np.zeros((2, 1)), np.array([[1e8 + 0.5]])
    Xn, _ = forward_pass(line, Xl, Ul, np.zeros((1, 1)), np.zeros((1, 1, 1)), np.ones(1),
                         -np.full(1, np.inf), np.full(1, np.inf))
    assert np.isnan(Xn[0, 1, 0])  # 1e8 + 0.5 > max_state = 1e8
    # a compiled rollout that lands exactly on max_state is kept, as on the protocol path
    shift = OdeDynamics(lambda x, u: u, 1, 1, 1.0, "euler", name="shift")  # x + u, exact
    Xe, _ = forward_pass(shift, Xl, np.array([[1e8]]), np.zeros((1, 1)), np.zeros((1, 1, 1)),
                         np.ones(1), -np.full(1, np.inf), np.full(1, np.inf))
    assert compiled_dynamics(shift) is not None and Xe[0, 1, 0] == 1e8
