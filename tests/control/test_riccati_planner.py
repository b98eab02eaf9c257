"""solve_riccati: one Gauss-Newton step around the initial trajectory; its options and callback.

On a nonlinear problem the plan depends on the expansion point, so each form of ``init`` is
checked against :func:`solve_lq` at the trajectory it names (the same computation: equal to
round-off, 1e-12 relative).
"""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.control.costs.quadratic_cost import QuadraticCost
from ocskills.control.dynamics.linearize import linearize_trajectory
from ocskills.control.ilqg.forward import rollout_open_loop
from ocskills.control.info import IterationRecord, PhaseCalls, PhaseTimings
from ocskills.control.lq.options import RiccatiOptions
from ocskills.control.lq.planner import solve_riccati
from ocskills.control.lq.riccati import solve_lq
from ocskills.control.plan import Plan
from ocskills.control.problem import OptimalControlProblem
from ocskills.core.exceptions import ConfigError
from ocskills.core.types import FloatArray

T = 25


def _pendulum() -> OptimalControlProblem:
    from ocskills.robots.catalog import robot_spec
    from ocskills.symbolic.model import SymbolicModel

    dyn = SymbolicModel.from_spec(robot_spec("pendulum")).discrete(0.02, "rk4")
    cost = QuadraticCost(np.diag([1.0, 0.1]), [[0.01]], T, x_ref=[0.5, 0.0])
    return OptimalControlProblem(dyn, cost, np.array([1.0, 0.0]))


def _around(problem: OptimalControlProblem, X: FloatArray, U: FloatArray) -> Plan:
    lin = linearize_trajectory(problem.dynamics, X, U)
    return solve_lq(lin, problem.cost.quadratize(X, U), problem.x0, X, U)


def _close(a: Plan, b: Plan) -> bool:
    return bool(np.allclose(a.u, b.u, rtol=1e-12, atol=1e-12)
                and np.allclose(a.K, b.K, rtol=1e-12, atol=1e-12))


def test_each_init_form_is_the_expansion_point() -> None:
    problem = _pendulum()
    U0 = np.zeros((T, 1))
    default = solve_riccati(problem)  # no options, no init: U = 0 rolled out
    assert _close(default, _around(problem, rollout_open_loop(problem.dynamics, problem.x0, U0),
                                   U0))
    U1 = np.full((T, 1), 0.8)
    X1 = rollout_open_loop(problem.dynamics, problem.x0, U1)
    from_u = solve_riccati(problem, RiccatiOptions(), init=U1)
    assert _close(from_u, _around(problem, X1, U1))
    assert not _close(from_u, default)  # nonlinear: the expansion point matters
    X2 = X1 + 0.05  # a pair is taken as given, not rolled out again
    from_pair = solve_riccati(problem, init=(X2, U1))
    assert _close(from_pair, _around(problem, X2, U1)) and not _close(from_pair, from_u)


def test_options_noise_and_callback_record() -> None:
    problem = _pendulum()
    W, Su = 1e-3 * np.eye(2), np.array([[0.04]])
    records: list[IterationRecord] = []
    plan = solve_riccati(problem, RiccatiOptions(process_noise=W, control_noise=Su),
                         callback=records.append)
    U0 = np.zeros((T, 1))
    X0 = rollout_open_loop(problem.dynamics, problem.x0, U0)
    lin = linearize_trajectory(problem.dynamics, X0, U0)
    ref = solve_lq(lin, problem.cost.quadratize(X0, U0), problem.x0, X0, U0, W=W,
                   control_cov=Su)
    assert ref.info.expected_cost is not None and plan.info.expected_cost is not None
    assert plan.info.expected_cost == pytest.approx(ref.info.expected_cost, rel=1e-12)
    (rec,) = records
    assert (rec.iteration, rec.regularization, rec.step, rec.accepted) == (1, 0.0, 1.0, True)
    assert rec.cost == plan.cost and isinstance(rec.timings, PhaseTimings)
    assert plan.info.stop_reason == "solved" and plan.info.calls == PhaseCalls(1, 1, 1, 1)
    assert isinstance(plan.info.timings, PhaseTimings) and all(s > 0 for s in plan.info.timings)
    stopped = solve_riccati(problem, callback=lambda record: True)
    assert stopped.info.stop_reason == "callback"


def test_bounds_and_bad_noise_are_refused() -> None:
    problem = _pendulum()
    bounded = OptimalControlProblem(problem.dynamics, problem.cost, problem.x0,
                                    u_bounds=(-1.0, 1.0))
    with pytest.raises(ConfigError, match=(
            r"^the Riccati solver takes no bounds; plan a bounded problem with ILQGOptions or "
            r"AicoOptions$")):
        solve_riccati(bounded)
    for name in ("process_noise", "control_noise"):
        with pytest.raises(ConfigError, match=(
                rf"^RiccatiOptions\.{name} must be an array of at least 2 dimensions, finite, "
                r"got 0\.1$")):
            RiccatiOptions(**{name: 0.1})
