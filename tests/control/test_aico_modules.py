"""AICO module split: per-phase timings, the guard's lambda schedule, tracking setup."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.control.aico.driver import aico
from ocskills.control.aico.guard import (
    MAX_PROXIMAL_WEIGHT,
    MIN_PROXIMAL_RATIO,
    PROXIMAL_FACTOR,
    Iterate,
    proximal_iterations,
    settled,
)
from ocskills.control.dynamics.linear_dynamics import random_lq_problem
from ocskills.control.tracking.controllers import DesiredTrajectory, InverseDynamicsPolicy
from ocskills.control.tracking.id_qp import ConstrainedInverseDynamicsPolicy
from ocskills.core.exceptions import DivergenceError, ShapeError, SolverError
from ocskills.robots.catalog import robot_spec
from ocskills.symbolic.model import SymbolicModel


def test_driver_times_each_phase_once_per_sweep() -> None:
    """AICO's phase record: one linearization, cost expansion, sweep and simulation per sweep."""
    dyn, cost, x0 = random_lq_problem(1, T=10)
    plan = aico(dyn, cost, x0, max_iter=5)
    assert tuple(plan.info.calls) == (plan.iterations,) * 4
    assert all(seconds > 0 for seconds in plan.info.timings)


def _iterate(L: float) -> Iterate:
    z = np.zeros((1, 1))
    return Iterate(np.zeros((2, 1)), z, z, np.zeros((1, 1, 1)), L, None, np.zeros((1, 1, 1)))


def test_guard_schedule_rejects_raises_and_lowers_lambda() -> None:
    """A step that fails for lam < 1e3 and else halves L: lambda *10 per rejection, /10 per
    acceptance, 0 below MIN_PROXIMAL_RATIO * weight; exact bookkeeping."""
    seen: list[float] = []

    def step(state: Iterate, first: bool, lam: float, index: int) -> Iterate:
        seen.append(lam)
        if 0.0 < lam < 1e3:
            raise SolverError("too little damping")
        return _iterate(0.5 * state.L)

    run = proximal_iterations(step, _iterate(8.0), max_iter=6, proximal_weight=1.0, tol=0.0,
                              sweeps_before=2)
    # 1, 10, 100 rejected; 1000 accepted -> 100 rejected -> 1000 accepted -> 100
    assert seen == [1.0, 10.0, 100.0, 1000.0, 100.0, 1000.0]
    assert (run.accepted, run.rejected, run.sweeps) == (2, 4, 8)
    assert run.history == [8.0, 4.0, 2.0] and run.lam == 1000.0 / PROXIMAL_FACTOR
    assert not run.converged
    # accepted sweeps that keep lowering L: lambda / 10 each time, 0 once below
    # MIN_PROXIMAL_RATIO * weight, then 0 for good (the plain sweep)
    lams: list[float] = []

    def better(state: Iterate, first: bool, lam: float, index: int) -> Iterate:
        lams.append(lam)
        return _iterate(0.5 * state.L)

    run = proximal_iterations(better, _iterate(1.0), max_iter=8, proximal_weight=1.0, tol=0.0)
    positive = [x for x in lams if x > 0]
    assert lams == positive + [0.0] * (len(lams) - len(positive)) and len(positive) < len(lams)
    np.testing.assert_allclose(positive, PROXIMAL_FACTOR ** -np.arange(len(positive)),
                               rtol=1e-12)
    assert positive[-1] / PROXIMAL_FACTOR < MIN_PROXIMAL_RATIO <= positive[-1] * (1 + 1e-12)
    assert run.accepted == 8 and run.rejected == 0 and not run.converged  # L keeps halving


def test_guard_gives_up_beyond_the_largest_weight() -> None:
    def step(state: Iterate, first: bool, lam: float, index: int) -> Iterate:
        raise DivergenceError(f"sweep {index} diverged")

    with pytest.raises(DivergenceError, match="no sweep of the Levenberg-Marquardt guard") as exc:
        proximal_iterations(step, _iterate(1.0), max_iter=100, proximal_weight=1.0, tol=1e-6)
    assert isinstance(exc.value.__cause__, DivergenceError)
    # lambda = 1, 10, ..., 1e12 fail (13 sweeps), 1e13 > MAX_PROXIMAL_WEIGHT stops
    assert f"({int(np.log10(MAX_PROXIMAL_WEIGHT)) + 1} sweeps" in str(exc.value)


def test_settled_is_relative_with_a_floor() -> None:
    assert settled(1.0 + 1e-7, 1.0, 1e-6) and not settled(1.0 + 1e-5, 1.0, 1e-6)
    assert settled(1e-19, 0.0, 1e-6)  # |prev| floored at 1e-12
    assert not settled(1e-17, 0.0, 1e-6)


@pytest.fixture(scope="module")
def double_pendulum() -> SymbolicModel:
    return SymbolicModel.from_spec(robot_spec("double_pendulum"))


def test_id_policies_share_gains_and_desired_acceleration(double_pendulum: SymbolicModel) -> None:
    dt = 0.01
    t = np.arange(21)[:, None] * dt
    traj = DesiredTrajectory.from_positions(np.hstack([np.sin(3 * t), np.cos(2 * t)]), dt)
    plain = InverseDynamicsPolicy(double_pendulum, traj, [30.0, 40.0], 7.0)
    qp = ConstrainedInverseDynamicsPolicy(double_pendulum, traj, [30.0, 40.0], 7.0, -5.0, 5.0)
    x = np.array([0.1, -0.2, 0.3, 0.4])
    z = plain.desired_acceleration(x, 4)
    y, yd, ydd = traj.at(4)
    assert ydd is not None
    expected = np.array([30.0, 40.0]) * (y - x[:2]) + 7.0 * (yd - x[2:]) + ydd
    np.testing.assert_allclose(z, expected, rtol=1e-14)  # the PD law of ch. 5.2.6
    np.testing.assert_array_equal(qp.desired_acceleration(x, 4), z)
    np.testing.assert_array_equal(qp.problem(x, 4).qdd_des, z)
    three = DesiredTrajectory.from_positions(np.zeros((5, 3)), dt)
    for make in (lambda: InverseDynamicsPolicy(double_pendulum, three, 1.0, 1.0),
                 lambda: ConstrainedInverseDynamicsPolicy(double_pendulum, three, 1.0, 1.0,
                                                          -1.0, 1.0)):
        with pytest.raises(ShapeError, match="model actuation matrix"):
            make()
