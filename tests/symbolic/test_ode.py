"""OdeDynamics and the integrators: exact Jacobians, batching, convergence order, errors."""

from __future__ import annotations

from collections.abc import Callable

import casadi as ca
import numpy as np
import pytest
import scipy.linalg

from ocskills.core import (
    ConfigError,
    DivergenceError,
    NonFiniteError,
    ShapeError,
    UnknownNameError,
)
from ocskills.core.protocols import Dynamics
from ocskills.robots.catalog import robot_spec
from ocskills.symbolic.integrators import INTEGRATORS
from ocskills.symbolic.model import SymbolicModel
from ocskills.symbolic.ode import OdeDynamics

ACROBOT = SymbolicModel.from_spec(robot_spec("acrobot"))

# linear mechanical test system x = [q, qd], x_dot = A x + B u (a damped oscillator with two
# inputs); q_dot = qd as semi-implicit Euler requires
A_LIN = np.array([[0.0, 1.0], [-4.0, -0.3]])
B_LIN = np.array([[0.0, 0.0], [1.0, -0.2]])


def _linear(x: ca.SX, u: ca.SX) -> ca.SX:
    return ca.DM(A_LIN) @ x + ca.DM(B_LIN) @ u


def _pendulum_like(x: ca.SX, u: ca.SX) -> ca.SX:
    """A nonlinear mechanical system x = [q, qd] with an input-dependent damping."""
    return ca.vertcat(x[1], -9.0 * ca.sin(x[0]) - 0.4 * x[1] * (1 + u[0] ** 2) + u[0])


def _systems(integrator: str) -> list[OdeDynamics]:
    return [
        OdeDynamics(_pendulum_like, 2, 1, 0.05, integrator, n_q=1, substeps=2),
        ACROBOT.discrete(0.02, integrator),
    ]


def _fd_jacobians(dyn: OdeDynamics, x: np.ndarray, u: np.ndarray,
                  h: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    def cols(z: np.ndarray, fn: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
        out = []
        for k in range(z.size):
            dz = np.zeros_like(z)
            dz[k] = h
            out.append((fn(z + dz) - fn(z - dz)) / (2 * h))
        return np.stack(out, axis=1)

    return cols(x, lambda v: dyn.step(v, u)), cols(u, lambda v: dyn.step(x, v))


@pytest.mark.parametrize("integrator", sorted(INTEGRATORS))
def test_jacobians_match_central_differences(integrator: str) -> None:
    rng = np.random.default_rng(21)
    for dyn in _systems(integrator):
        for _ in range(3):
            x = rng.uniform(-1.5, 1.5, dyn.n_x)
            u = rng.uniform(-2.0, 2.0, dyn.n_u)
            a, b = dyn.jacobians(x, u)
            a_fd, b_fd = _fd_jacobians(dyn, x, u)
            # central differences with h = 1e-6: error ~1e-10; tolerance 1e-6
            np.testing.assert_allclose(a, a_fd, atol=1e-6)
            np.testing.assert_allclose(b, b_fd, atol=1e-6)


@pytest.mark.parametrize("integrator", sorted(INTEGRATORS))
def test_batched_evaluation_equals_a_loop(integrator: str) -> None:
    rng = np.random.default_rng(22)
    for dyn in _systems(integrator):
        xs = rng.uniform(-1.0, 1.0, (7, dyn.n_x))
        us = rng.uniform(-1.0, 1.0, (7, dyn.n_u))
        step = dyn.step(xs, us)
        a, b = dyn.jacobians(xs, us)
        cont = dyn.continuous(xs, us)
        assert step.shape == xs.shape
        assert a.shape == (7, dyn.n_x, dyn.n_x) and b.shape == (7, dyn.n_x, dyn.n_u)
        for k in range(7):
            # tolerance 1e-12: the same expression evaluated serially
            np.testing.assert_allclose(step[k], dyn.step(xs[k], us[k]), rtol=0, atol=1e-12)
            a_k, b_k = dyn.jacobians(xs[k], us[k])
            np.testing.assert_allclose(a[k], a_k, rtol=0, atol=1e-12)
            np.testing.assert_allclose(b[k], b_k, rtol=0, atol=1e-12)
            np.testing.assert_allclose(cont[k], dyn.continuous(xs[k], us[k]), rtol=0,
                                       atol=1e-12)


def _exact_linear(x0: np.ndarray, u: np.ndarray, t: float) -> np.ndarray:
    """x(t) of x_dot = A x + B u with u constant: expm of [[A, B], [0, 0]] t."""
    n, m = B_LIN.shape
    aug = np.zeros((n + m, n + m))
    aug[:n, :n], aug[:n, n:] = A_LIN, B_LIN
    phi = scipy.linalg.expm(aug * t)
    return phi[:n, :n] @ x0 + phi[:n, n:] @ u


@pytest.mark.parametrize(("integrator", "order"),
                         [("rk4", 4), ("euler", 1), ("semi_implicit_euler", 1)])
def test_convergence_order_on_a_linear_system(integrator: str, order: int) -> None:
    x0, u, horizon = np.array([1.0, -0.5]), np.array([0.3, -0.7]), 1.0
    exact = _exact_linear(x0, u, horizon)
    errors = []
    for substeps in (8, 16, 32, 64):
        dyn = OdeDynamics(_linear, 2, 2, horizon, integrator, n_q=1, substeps=substeps)
        errors.append(np.linalg.norm(dyn.step(x0, u) - exact))
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    # halving the step divides the global error by 2^order; tolerance 0.25 on the rate
    np.testing.assert_allclose(rates, order, atol=0.25)
    if integrator == "rk4":
        assert errors[-1] < 1e-7  # measured 2.6e-8 at 64 substeps of 1/64 s


def test_rk4_is_exact_to_rounding_for_a_small_linear_step() -> None:
    x0, u = np.array([0.2, 0.1]), np.array([1.0, 0.0])
    dyn = OdeDynamics(_linear, 2, 2, 1e-3, "rk4")
    # local error O(dt^5) ~ 1e-15 times the system's scale; tolerance 1e-13
    np.testing.assert_allclose(dyn.step(x0, u), _exact_linear(x0, u, 1e-3), atol=1e-13)
    a, b = dyn.jacobians(x0, u)
    # A of RK4 is the 4th-order Taylor polynomial of expm(A dt): error ~ (|A| dt)^5 / 120
    np.testing.assert_allclose(a, scipy.linalg.expm(A_LIN * 1e-3), atol=1e-14)


def test_semi_implicit_euler_matches_its_definition() -> None:
    dt = 0.01
    dyn = ACROBOT.discrete(dt, "semi_implicit_euler")
    rng = np.random.default_rng(23)
    for _ in range(5):
        q, qd, u = rng.uniform(-2, 2, 2), rng.uniform(-2, 2, 2), rng.uniform(-5, 5, 1)
        qd_next = qd + dt * ACROBOT.forward_dynamics(q, qd, ACROBOT.actuation_matrix @ u)
        q_next = q + dt * qd_next
        # the same floating-point operations: equal to the last bit (tolerance 1e-15 relative)
        np.testing.assert_allclose(dyn.step(np.concatenate([q, qd]), u),
                                   np.concatenate([q_next, qd_next]), rtol=1e-15, atol=1e-15)
        explicit = q + dt * qd
        assert not np.allclose(dyn.step(np.concatenate([q, qd]), u)[:2], explicit, atol=1e-9)


def test_euler_and_continuous_definitions() -> None:
    dyn = OdeDynamics(_pendulum_like, 2, 1, 0.1, "euler")
    x, u = np.array([0.4, -0.3]), np.array([0.8])
    xdot = dyn.continuous(x, u)
    expected = [x[1], -9.0 * np.sin(x[0]) - 0.4 * x[1] * (1 + u[0] ** 2) + u[0]]
    np.testing.assert_allclose(xdot, expected, rtol=1e-15)  # tolerance: rounding
    np.testing.assert_allclose(dyn.step(x, u), x + 0.1 * xdot, rtol=1e-15)


def test_protocol_and_properties() -> None:
    dyn = OdeDynamics(_linear, 2, 2, 0.05, "rk4", substeps=3)
    assert isinstance(dyn, Dynamics)
    assert (dyn.n_x, dyn.n_u, dyn.dt, dyn.substeps, dyn.integrator_name) == (2, 2, 0.05, 3, "rk4")


def test_bad_inputs_raise() -> None:
    dyn = OdeDynamics(_linear, 2, 2, 0.05)
    good_x, good_u = np.zeros(2), np.zeros(2)
    with pytest.raises(ShapeError, match=r"x must have shape \(2,\)"):
        dyn.step(np.zeros(3), good_u)
    with pytest.raises(ShapeError, match="u must have shape"):
        dyn.step(good_x, np.zeros(1))
    with pytest.raises(ShapeError, match="u must have shape"):
        dyn.jacobians(np.zeros((4, 2)), np.zeros((3, 2)))
    with pytest.raises(ShapeError, match="x must have shape"):
        dyn.step(np.zeros((4, 3)), np.zeros((4, 2)))
    with pytest.raises(ShapeError, match=r"x must have shape \(2,\), got shape \(2, 2, 2\)"):
        dyn.step(np.zeros((2, 2, 2)), good_u)
    with pytest.raises(NonFiniteError, match="x must be finite"):
        dyn.step(np.array([0.0, np.nan]), good_u)
    with pytest.raises(NonFiniteError, match="u must be finite"):
        dyn.jacobians(good_x, np.array([np.inf, 0.0]))


def test_bad_configuration_raises() -> None:
    with pytest.raises(UnknownNameError, match="unknown integrator 'midpoint'; valid"):
        OdeDynamics(_linear, 2, 2, 0.05, "midpoint")
    for dt in (0.0, -0.1, float("nan"), float("inf")):
        with pytest.raises(ConfigError, match="time step"):
            OdeDynamics(_linear, 2, 2, dt)
    with pytest.raises(ConfigError, match="substeps"):
        OdeDynamics(_linear, 2, 2, 0.05, substeps=0)
    with pytest.raises(ConfigError, match="semi-implicit Euler needs"):
        OdeDynamics(_linear, 2, 2, 0.05, "semi_implicit_euler")
    with pytest.raises(ShapeError, match=r"f\(x, u\)"):
        OdeDynamics(lambda x, u: x[:1], 2, 2, 0.05)


def test_non_finite_step_raises_divergence_error() -> None:
    dyn = OdeDynamics(lambda x, u: 1.0 / (x - 1.0), 1, 1, 0.1, "euler")
    with pytest.raises(DivergenceError, match=(
            r"^dynamics step produced non-finite states from finite inputs \(dt=0\.1\); "
            r"reduce dt or the controls$")):
        dyn.step(np.array([1.0]), np.array([0.0]))


def test_semi_implicit_euler_message_in_full() -> None:
    # the whole message, so a changed text or a wrong length in it is noticed
    with pytest.raises(ConfigError, match=(
            r"^semi-implicit Euler needs a mechanical state x = \[q, qd\] and n_q = len\(x\) / 2, "
            r"got n_q=None for len\(x\)=2$")):
        OdeDynamics(_linear, 2, 2, 0.05, "semi_implicit_euler")
    with pytest.raises(ConfigError, match=r"got n_q=2 for len\(x\)=2$"):
        OdeDynamics(_linear, 2, 2, 0.05, "semi_implicit_euler", n_q=2)


def test_dense_and_mapped_functions_are_built_once() -> None:
    # the documented cache ("built on first use"): the same CasADi objects on later calls, one
    # dense function per kind and one mapped copy per (kind, batch size)
    dyn = OdeDynamics(_linear, 2, 2, 0.05, "rk4")
    xs, us = np.zeros((3, 2)), np.ones((3, 2))
    for call in (dyn.step, dyn.jacobians, dyn.continuous):
        call(xs[0], us[0])
        call(xs, us)
    dense, mapped = dict(dyn._dense), dict(dyn._mapped)
    assert len(dense) == 3 and len(mapped) == 3
    assert all(isinstance(fn, ca.Function) for fn in [*dense.values(), *mapped.values()])
    for call in (dyn.step, dyn.jacobians, dyn.continuous):
        call(xs[0], us[0])
        call(xs, us)
    assert all(dyn._dense[k] is fn for k, fn in dense.items())
    assert all(dyn._mapped[k] is fn for k, fn in mapped.items())


def test_public_functions_signatures() -> None:
    # step_function & co. are public (planners compile rollouts from them): their names and the
    # names of their inputs and outputs are part of the interface
    dyn = OdeDynamics(_pendulum_like, 2, 1, 0.05, "semi_implicit_euler", n_q=1)
    assert dyn.n_q == 1
    signatures = [(fn.name(), fn.name_in(), fn.name_out()) for fn in
                  (dyn.continuous_function, dyn.step_function, dyn.jacobian_function)]
    assert signatures == [("dynamics_f", ["x", "u"], ["xdot"]),
                          ("dynamics_step", ["x", "u"], ["x_next"]),
                          ("dynamics_jac", ["x", "u"], ["A", "B"])]
    x, u = np.array([0.4, -0.3]), np.array([0.8])
    # called by keyword, the public function gives the step (tolerance: rounding)
    x_next = np.asarray(dyn.step_function(x=x, u=u)["x_next"]).ravel()
    np.testing.assert_allclose(x_next, dyn.step(x, u), rtol=1e-15, atol=1e-15)
    with pytest.raises(ShapeError,
                       match=r"^f\(x, u\) must have shape \(2, 1\), got shape \(1, 1\)$"):
        OdeDynamics(lambda x, u: x[:1], 2, 2, 0.05)
