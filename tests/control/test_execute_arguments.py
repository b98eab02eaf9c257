"""Executing plans and policies: defaults and overrides, the batched and the looped paths' reports.

Written against the survivors of the mutation run of ``control/validation/`` (session 10,
``docs/mutation/control_tracking_local_validation.md``): a plan's ``x0``, bounds and predicted
cost as defaults that explicit arguments override; the looped fall-back's report field by field
against single executions (seeds as given, one seed, no twin, an exactly zero state difference);
the batched path's arguments on a two-input linear model (noise per input as
``make_rng(s).standard_normal((T, n_u)) * sigma``, the closed-form states, messages in full);
the batched MuJoCo path used for a linear feedback law. Deterministic (seeds stated); exact
comparisons unless a tolerance is given.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
import scipy.linalg as sla
from exact_message import full

import ocskills.control.validation.execute_batch as batch_module
from ocskills.control.costs.quadratic_cost import QuadraticCost
from ocskills.control.dynamics.linear_dynamics import LinearDynamics
from ocskills.control.info import SolveInfo
from ocskills.control.plan import Plan, TimeVaryingLinearPolicy
from ocskills.control.tracking.controllers import DesiredTrajectory, PDPolicy
from ocskills.control.validation.execute import bound_violation as bound_violation_fn
from ocskills.control.validation.execute import execute
from ocskills.control.validation.execute_batch import execute_batch
from ocskills.core.exceptions import ConfigError, DivergenceError, ShapeError
from ocskills.core.seeding import make_rng
from ocskills.robots.catalog import robot_spec
from ocskills.sim.twin import MujocoTwin
from ocskills.symbolic.model import SymbolicModel
from ocskills.symbolic.ode import OdeDynamics

DT, T = 0.01, 20
Q, R = np.diag([10.0, 1.0]), np.array([[0.1]])
Pendulum = tuple[OdeDynamics, MujocoTwin]
FREE = (np.full(2, -np.inf), np.full(2, np.inf))


@pytest.fixture(scope="module")
def pendulum() -> Pendulum:
    spec = robot_spec("pendulum")
    return (SymbolicModel.from_spec(spec).discrete(DT, "semi_implicit_euler"),
            MujocoTwin.from_spec(spec, DT))


def _lqr_plan(dyn: OdeDynamics) -> Plan[SolveInfo]:
    """The pendulum's LQR law near the top, bounds +-5 Nm, with its own closed-loop run."""
    A, B = dyn.jacobians(np.zeros(2), np.zeros(1))
    P = sla.solve_discrete_are(A, B, Q, R)
    K = -np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    pol = TimeVaryingLinearPolicy(np.repeat(K[None], T, 0), np.zeros((T, 1)), np.array([-5.0]),
                                  np.array([5.0]))
    x = [np.array([0.2, 0.1])]
    for t in range(T):
        x.append(dyn.step(x[-1], pol.act(x[-1], t)))
    X = np.array(x)
    U = np.array([pol.act(X[t], t) for t in range(T)])
    cost = QuadraticCost(Q, R, T)
    return Plan(X, U, pol.K, pol.k, cost.total(X, U), (cost.total(X, U),), True, 1, pol.u_low,
                pol.u_high)


def test_plan_supplies_defaults_that_arguments_override(pendulum: Pendulum) -> None:
    """Noise of 20 Nm saturates both bounds: the applied controls reach exactly the bounds in
    force (the plan's +-5 by default, +-0.5 when given)."""
    dyn, _ = pendulum
    plan, cost = _lqr_plan(dyn), QuadraticCost(Q, R, T)
    mine: dict[str, Any] = {"x0": [0.1, 0.0], "u_low": -0.5, "u_high": 0.5, "predicted_cost": 7.0}
    rep = execute(plan, dyn, cost, noise_std=20.0, seed=0)
    np.testing.assert_array_equal(rep.model.states[0], plan.x[0])
    np.testing.assert_array_equal(rep.u_low, [-5.0])
    np.testing.assert_array_equal(rep.u_high, [5.0])
    assert rep.model.controls.min() == -5.0 and rep.model.controls.max() == 5.0
    assert rep.predicted_cost == plan.cost
    rep = execute(plan, dyn, cost, noise_std=20.0, seed=0, **mine)
    np.testing.assert_array_equal(rep.model.states[0], [0.1, 0.0])
    np.testing.assert_array_equal(rep.u_low, [-0.5])
    np.testing.assert_array_equal(rep.u_high, [0.5])
    assert rep.model.controls.min() == -0.5 and rep.model.controls.max() == 0.5
    assert rep.predicted_cost == 7.0
    batch = execute_batch(plan, dyn, cost, seeds=[0, 1], noise_std=20.0)
    np.testing.assert_array_equal(batch.model_states[:, 0], [plan.x[0], plan.x[0]])
    assert batch.model_controls.min() == -5.0 and batch.model_controls.max() == 5.0
    assert batch.predicted_cost == plan.cost
    batch = execute_batch(plan, dyn, cost, seeds=[0, 1], noise_std=20.0, **mine)
    np.testing.assert_array_equal(batch.model_states[:, 0], [[0.1, 0.0], [0.1, 0.0]])
    assert batch.model_controls.min() == -0.5 and batch.model_controls.max() == 0.5
    assert batch.predicted_cost == 7.0


@pytest.mark.parametrize("seeds", [[True], [1.5], [0, "1"]])
def test_seeds_must_be_non_negative_ints(pendulum: Pendulum, seeds: list[Any]) -> None:
    dyn, _ = pendulum
    plan = _lqr_plan(dyn)
    message = f"seeds must be a non-empty sequence of non-negative ints, got {seeds!r}"
    with pytest.raises(ConfigError, match=full(message)):
        execute_batch(plan, dyn, QuadraticCost(Q, R, T), seeds=seeds)
    batch = execute_batch(plan, dyn, QuadraticCost(Q, R, T), seeds=[np.int64(2)])  # type: ignore[list-item]
    assert batch.seeds == (2,) and type(batch.seeds[0]) is int


def _pd(target: float = 0.0) -> PDPolicy:
    y = np.full((T + 1, 1), target)
    return PDPolicy(DesiredTrajectory(y, np.zeros((T + 1, 1))), 40.0, 5.0)


def test_looped_report_is_the_single_executions(pendulum: Pendulum) -> None:
    """A PD law runs seed by seed: every field is the corresponding single execution's (the
    noise of seed ``s`` included; unclipped 1 Nm bounds so both violations are > 0)."""
    dyn, twin = pendulum
    cost = QuadraticCost(Q, R, T)
    kw: dict[str, Any] = {"u_low": -1.0, "u_high": 1.0, "noise_std": 0.5,
                          "predicted_cost": 2.5, "clip": False}
    looped = execute_batch(_pd(), dyn, cost, [0.4, 0.0], seeds=[7, 3], twin=twin, **kw)
    singles = [execute(_pd(), dyn, cost, [0.4, 0.0], twin=twin, seed=s, **kw) for s in (7, 3)]
    assert looped.seeds == (7, 3)
    for b, r in enumerate(singles):
        assert r.mujoco is not None
        np.testing.assert_array_equal(looped.noise[b], make_rng([7, 3][b]).standard_normal(
            (T, 1)) * 0.5)
        np.testing.assert_array_equal(looped.model_states[b], r.model.states)
        np.testing.assert_array_equal(looped.model_controls[b], r.model.controls)
        np.testing.assert_array_equal(looped.commanded[b], r.model.info["commanded"])
        np.testing.assert_array_equal(looped.noise[b], r.model.info["noise"])
        assert looped.mujoco_states is not None and looped.mujoco_controls is not None
        np.testing.assert_array_equal(looped.mujoco_states[b], r.mujoco.states)
        np.testing.assert_array_equal(looped.mujoco_controls[b], r.mujoco.controls)
    assert looped.mujoco_costs is not None
    np.testing.assert_array_equal(looped.mujoco_costs, [r.mujoco_cost for r in singles])
    assert looped.predicted_cost == 2.5
    assert looped.commanded_violation == max(r.commanded_violation for r in singles) > 0
    assert looped.applied_violation == max(r.applied_violation for r in singles) > 0
    diffs = [r.max_state_difference or 0.0 for r in singles]
    assert looped.max_state_difference == max(diffs) > 0
    one = execute_batch(_pd(), dyn, cost, [0.4, 0.0], seeds=[3], twin=twin, **kw)
    assert one.seeds == (3,) and one.predicted_cost == 2.5 and one.mujoco_costs is not None
    np.testing.assert_array_equal(one.model_states[0], singles[1].model.states)
    alone = execute_batch(_pd(), dyn, cost, [0.4, 0.0], seeds=[3], **kw)
    assert alone.mujoco_states is None and alone.mujoco_controls is None
    assert alone.mujoco_costs is None and alone.max_state_difference is None


def test_looped_zero_state_difference_is_zero(pendulum: Pendulum) -> None:
    """At rest upright with no noise, model and MuJoCo stay exactly at 0: difference 0.0."""
    dyn, twin = pendulum
    rep = execute_batch(_pd(), dyn, QuadraticCost(Q, R, T), [0.0, 0.0], seeds=[0], twin=twin)
    assert rep.max_state_difference == 0.0


def _linear() -> tuple[LinearDynamics, TimeVaryingLinearPolicy, QuadraticCost]:
    """Two inputs: ``x+ = A x + B u`` with zero feedback, so ``u_t = clip(eps_t)``."""
    A = np.array([[1.0, 0.1], [0.0, 1.0]])
    B = np.array([[0.5, 0.0], [0.1, 0.2]])
    pol = TimeVaryingLinearPolicy(np.zeros((T, 2, 2)), np.zeros((T, 2)), *FREE)
    return LinearDynamics(A, B), pol, QuadraticCost(np.eye(2), np.eye(2), T)


def test_batched_path_noise_bounds_and_states() -> None:
    dyn, pol, cost = _linear()
    sigma = np.array([0.5, 2.0])
    rep = execute_batch(pol, dyn, cost, [1.0, -1.0], seeds=[4, 9], noise_std=sigma,
                        u_high=0.3)
    for b, s in enumerate((4, 9)):
        eps = make_rng(s).standard_normal((T, 2)) * sigma
        np.testing.assert_array_equal(rep.noise[b], eps)
        np.testing.assert_array_equal(rep.model_controls[b], np.minimum(eps, 0.3))
        x = [np.array([1.0, -1.0])]
        for t in range(T):
            x.append(dyn.A @ x[-1] + dyn.B @ np.minimum(eps[t], 0.3))
        np.testing.assert_allclose(rep.model_states[b], np.array(x), rtol=0, atol=1e-12)
    assert rep.model_controls.max() == 0.3 and rep.model_controls.min() < -1.0
    scalar = execute_batch(pol, dyn, cost, [1.0, -1.0], seeds=[4], noise_std=0.5)
    np.testing.assert_array_equal(scalar.noise[0], make_rng(4).standard_normal((T, 2)) * 0.5)


@pytest.mark.parametrize(("kwargs", "error", "message"), [
    ({"x0": None}, ConfigError, "x0 is required unless a Plan is executed"),
    ({"x0": [1.0, 0.0, 0.0]}, ShapeError, "x0 must have shape (2,), got shape (3,)"),
    ({"noise_std": [0.1, 0.2, 0.3]}, ShapeError, "noise_std must have shape (2,), got shape (3,)"),
    ({"noise_std": -1.0}, ConfigError, "noise_std must be >= 0, got [-1. -1.]"),
    ({"policy": TimeVaryingLinearPolicy(np.zeros((T, 2, 3)), np.zeros((T, 2)), *FREE)}, ConfigError,
     "policy gains have shape (2, 3), the dynamics need (2, 2)"),
])
def test_batched_path_names_each_argument(kwargs: dict[str, Any], error: type,
                                          message: str) -> None:
    dyn, pol, cost = _linear()
    args: dict[str, Any] = {"policy": pol, "x0": [1.0, 0.0], **kwargs}
    with pytest.raises(error, match=full(message)):
        execute_batch(args.pop("policy"), dyn, cost, args.pop("x0"), seeds=[0], **args)


def test_linear_feedback_with_a_twin_runs_batched(pendulum: Pendulum,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    """A TimeVaryingLinearPolicy with a MujocoTwin takes the batched MuJoCo path, not the
    seed-by-seed executions (which are disabled here); a PD law takes the loop."""
    dyn, twin = pendulum
    plan = _lqr_plan(dyn)

    def no_single(*args: Any, **kwargs: Any) -> None:
        raise AssertionError("executed seed by seed")

    monkeypatch.setattr(batch_module, "execute", no_single)
    rep = execute_batch(plan, dyn, QuadraticCost(Q, R, T), seeds=[0, 1], twin=twin,
                        noise_std=0.1)
    assert rep.mujoco_costs is not None and rep.max_cost_gap is not None
    assert rep.max_cost_gap < 1e-8
    with pytest.raises(AssertionError, match=full("executed seed by seed")):
        execute_batch(_pd(), dyn, QuadraticCost(Q, R, T), [0.1, 0.0], seeds=[0], twin=twin)


class _Constant:
    """Open-loop constant torque."""

    def __init__(self, u: float) -> None:
        self.u = u

    def act(self, x: np.ndarray, t: int) -> np.ndarray:
        return np.array([self.u])


class _Drifting:
    """A simulator (``reset``/``step``, no ``set_state``, no ``.twin``) whose state drifts by
    ``+1`` per step whatever the control, or becomes NaN from step 3 on when ``explode``."""

    def __init__(self, explode: bool = False) -> None:
        self.explode, self.x, self.t = explode, np.zeros(2), 0

    def get_state(self) -> np.ndarray:
        return self.x.copy()

    def reset(self, x: np.ndarray) -> np.ndarray:
        self.x, self.t = np.asarray(x, dtype=np.float64).copy(), 0
        return self.x.copy()

    def step(self, u: np.ndarray) -> np.ndarray:
        self.t += 1
        self.x = np.full(2, np.nan) if self.explode and self.t >= 3 else self.x + [1.0, 0.0]
        return self.x.copy()


def test_report_records_backends_time_steps_and_missing_twin(pendulum: Pendulum) -> None:
    dyn, twin = pendulum
    cost = QuadraticCost(Q, R, T)
    rep = execute(_pd(), dyn, cost, [0.4, 0.0], twin=twin)
    assert rep.mujoco is not None
    assert rep.model.info["backend"] == "symbolic" and rep.mujoco.info["backend"] == "mujoco"
    assert rep.model.dt == DT and rep.mujoco.dt == DT
    alone = execute(_pd(), dyn, cost, [0.4, 0.0])
    assert alone.mujoco is None and alone.max_state_difference is None
    with pytest.raises(ConfigError, match=full("x0 is required unless a Plan is executed")):
        execute(_pd(), dyn, cost)


def test_bounds_tighter_than_the_ctrlrange_hold_in_mujoco(pendulum: Pendulum) -> None:
    """Clipped to +-2 Nm inside MuJoCo's +-5 ctrlrange: MuJoCo applies 2, not its own 5; with a
    task simulator (reset/step with a ``.twin``) and ``clip=False`` MuJoCo's clamp (5) is
    what is reported as applied."""
    from ocskills.tasks.rigid import TwinSimulator

    dyn, twin = pendulum
    cost = QuadraticCost(Q, R, T)
    rep = execute(_Constant(8.0), dyn, cost, [0.0, 0.0], twin=twin, u_low=-2.0, u_high=2.0)
    assert rep.mujoco is not None
    np.testing.assert_array_equal(rep.mujoco.controls, 2.0)
    assert rep.mujoco_cost == pytest.approx(rep.model_cost, rel=1e-8)
    sim = TwinSimulator(robot_spec("pendulum"), DT, "semi_implicit_euler", 1)
    raw = execute(_Constant(8.0), dyn, cost, [0.0, 0.0], twin=sim, u_low=-2.0, u_high=2.0,
                  clip=False)
    assert raw.mujoco is not None
    np.testing.assert_array_equal(raw.mujoco.controls, 5.0)
    np.testing.assert_array_equal(raw.model.controls, 8.0)


def test_simulator_without_twin_and_its_violations(pendulum: Pendulum) -> None:
    """A drifting simulator (no ``set_state``, no ``.twin``) is driven through reset/step; its
    run's larger PD commands (the state runs away) set both violations (``clip=False``)."""
    dyn, _ = pendulum
    cost = QuadraticCost(Q, R, T)
    lo, hi = np.array([-1.0]), np.array([1.0])
    rep = execute(_pd(), dyn, cost, [0.1, 0.0], twin=_Drifting(), u_low=-1.0, u_high=1.0,  # type: ignore[arg-type]
                  clip=False)
    assert rep.mujoco is not None
    np.testing.assert_array_equal(rep.mujoco.states[:, 0], 0.1 + np.arange(T + 1))
    mj_viol = bound_violation_fn(rep.mujoco.info["commanded"], lo, hi)
    assert mj_viol > bound_violation_fn(rep.model.info["commanded"], lo, hi)
    assert rep.commanded_violation == mj_viol
    assert rep.applied_violation == bound_violation_fn(rep.mujoco.controls, lo, hi) == mj_viol
    with pytest.raises(DivergenceError,
                       match="^execution in MuJoCo produced a non-finite state at step"):
        execute(_pd(), dyn, cost, [0.1, 0.0], twin=_Drifting(explode=True))  # type: ignore[arg-type]


class _OnlyStep:
    def step(self, u: np.ndarray) -> np.ndarray:
        return np.zeros(2)


class _OnlySetState:
    def set_state(self, x: np.ndarray) -> None:
        pass


@pytest.mark.parametrize("twin", [_OnlyStep(), _OnlySetState(), None])
def test_objects_that_are_no_simulator_are_named(pendulum: Pendulum, twin: Any) -> None:
    dyn, _ = pendulum
    name = type(twin).__name__ if twin is not None else "int"
    message = ("twin must be a MujocoTwin or a simulator with reset(x) and step(u), got "
               f"{name}")
    with pytest.raises(ConfigError, match=full(message)):
        execute(_pd(), dyn, QuadraticCost(Q, R, T), [0.1, 0.0],
                twin=twin if twin is not None else 3)  # type: ignore[arg-type]


def test_bound_violation_of_one_and_of_no_entry() -> None:
    lo, hi = np.array([-5.0]), np.array([5.0])
    assert bound_violation_fn([[7.0]], lo, hi) == 2.0
    assert bound_violation_fn(np.zeros((0, 1)), lo, hi) == 0.0
    assert bound_violation_fn([[-6.5], [0.0]], lo, hi) == 1.5


def test_single_execution_noise_per_input() -> None:
    dyn, pol, cost = _linear()
    rep = execute(pol, dyn, cost, [1.0, -1.0], noise_std=[0.5, 2.0], seed=4)
    np.testing.assert_array_equal(rep.model.info["noise"],
                                  make_rng(4).standard_normal((T, 2)) * [0.5, 2.0])
    rep = execute(pol, dyn, cost, [1.0, -1.0], noise_std=0.5, seed=4)
    np.testing.assert_array_equal(rep.model.info["noise"],
                                  make_rng(4).standard_normal((T, 2)) * 0.5)
    with pytest.raises(ShapeError, match=full("noise_std must have shape (2,), got shape (3,)")):
        execute(pol, dyn, cost, [1.0, -1.0], noise_std=[0.1, 0.2, 0.3])


def test_batched_mujoco_report_is_the_single_executions(pendulum: Pendulum) -> None:
    """The batched MuJoCo path, unclipped (+-1 Nm bounds inside the +-5 ctrlrange, noise 8 Nm):
    every field equals the single executions' (1e-12; MuJoCo's clamp to +-5 on both sides)."""
    dyn, twin = pendulum
    plan, cost = _lqr_plan(dyn), QuadraticCost(Q, R, T)
    kw: dict[str, Any] = {"u_low": -1.0, "u_high": 1.0, "noise_std": 8.0, "clip": False}
    rep = execute_batch(plan, dyn, cost, seeds=[5, 6], twin=twin, **kw)
    singles = [execute(plan, dyn, cost, twin=twin, seed=s, **kw) for s in (5, 6)]
    assert rep.mujoco_states is not None and rep.mujoco_controls is not None
    for b, r in enumerate(singles):
        assert r.mujoco is not None
        np.testing.assert_allclose(rep.commanded[b], r.model.info["commanded"], rtol=0,
                                   atol=1e-12)
        np.testing.assert_allclose(rep.mujoco_states[b], r.mujoco.states, rtol=0, atol=1e-12)
        np.testing.assert_allclose(rep.mujoco_controls[b], r.mujoco.controls, rtol=0,
                                   atol=1e-12)
    assert rep.mujoco_controls.min() == -5.0 and rep.mujoco_controls.max() == 5.0
    assert rep.model_controls.max() > 5.0  # clip=False: the model applies the command
    diffs = [r.max_state_difference or 0.0 for r in singles]
    assert rep.max_state_difference == pytest.approx(max(diffs), rel=1e-9) and max(diffs) > 0
    assert rep.commanded_violation == pytest.approx(max(r.commanded_violation for r in singles),
                                                    rel=1e-12)
    assert rep.applied_violation == pytest.approx(max(r.applied_violation for r in singles),
                                                  rel=1e-12)
    clipped = execute_batch(plan, dyn, cost, seeds=[5], twin=twin, u_low=-1.0, u_high=1.0,
                            noise_std=8.0)
    assert clipped.mujoco_controls is not None
    assert clipped.mujoco_controls.min() == -1.0 and clipped.mujoco_controls.max() == 1.0
    alone = execute_batch(plan, dyn, cost, seeds=[5], **kw)
    assert alone.mujoco_states is None and alone.mujoco_controls is None
    assert alone.mujoco_costs is None and alone.max_state_difference is None


def test_batched_twin_substeps(pendulum: Pendulum) -> None:
    """A twin of dt / 2 is stepped twice per control: equal to single executions (1e-12)."""
    spec = robot_spec("pendulum")
    dyn2 = SymbolicModel.from_spec(spec).discrete(DT, "semi_implicit_euler", 2)
    fine = MujocoTwin.from_spec(spec, DT / 2)
    plan, cost = _lqr_plan(dyn2), QuadraticCost(Q, R, T)
    rep = execute_batch(plan, dyn2, cost, seeds=[1], twin=fine, noise_std=0.5)
    single = execute(plan, dyn2, cost, twin=fine, seed=1, noise_std=0.5)
    assert rep.mujoco_costs is not None and single.mujoco_cost is not None
    assert rep.mujoco_costs[0] == pytest.approx(single.mujoco_cost, rel=1e-12)


class _NanTwin:
    """A batchable twin whose roll-outs are NaN (a diverging simulation)."""

    dt = DT
    ctrl_range = (np.array([-5.0]), np.array([5.0]))

    def batch_rollout(self, x: np.ndarray, controls: np.ndarray) -> np.ndarray:
        return np.full((len(x), controls.shape[1] + 1, 2), np.nan)


def test_batched_mujoco_divergence_is_labelled(pendulum: Pendulum) -> None:
    dyn, _ = pendulum
    with pytest.raises(DivergenceError,
                       match="^batched execution in MuJoCo produced a non-finite state at step"):
        execute_batch(_lqr_plan(dyn), dyn, QuadraticCost(Q, R, T), seeds=[0], twin=_NanTwin())


class _DriftTwin:
    """A batchable twin whose states drift by ``+1`` rad per step whatever the control."""

    dt = DT
    ctrl_range = (np.array([-np.inf]), np.array([np.inf]))

    def batch_rollout(self, x: np.ndarray, controls: np.ndarray) -> np.ndarray:
        out = np.repeat(np.asarray(x)[:, None, :], controls.shape[1] + 1, axis=1)
        out[:, -1, 0] += 1.0
        return out


def test_batched_mujoco_violations_count(pendulum: Pendulum) -> None:
    """The drifting twin's run commands far more than the model's (feedback on a runaway
    state): both violations are the MuJoCo run's (``clip=False``, bounds +-1)."""
    dyn, _ = pendulum
    plan = _lqr_plan(dyn)
    free = TimeVaryingLinearPolicy(plan.K, plan.k, np.array([-np.inf]), np.array([np.inf]))
    lo, hi = np.array([-1.0]), np.array([1.0])
    rep = execute_batch(free, dyn, QuadraticCost(Q, R, T), [0.1, 0.0], seeds=[0],
                        twin=_DriftTwin(), u_low=-1.0, u_high=1.0, clip=False)
    assert rep.mujoco_controls is not None
    mj_applied = bound_violation_fn(rep.mujoco_controls, lo, hi)
    assert mj_applied > bound_violation_fn(rep.model_controls, lo, hi)
    assert rep.applied_violation == mj_applied
    assert rep.commanded_violation == mj_applied  # no noise: commanded = applied
