"""``solve``, ``warm_start``, the phase timer and ``stop_requested``: messages and bookkeeping.

Written against the survivors of the mutation run of the small ``control/`` modules (see
``docs/mutation/control_ilqg_driver.md``, "Small files"): each test pins a message in full,
a returned field or an exact sum that no other test looked at.
"""

from __future__ import annotations

import numpy as np
import pytest
from exact_message import full
from ilqg_lq_problems import random_lq_problem

from ocskills.control import ILQGOptions, OptimalControlProblem, Plan, solve
from ocskills.control import info as info_module
from ocskills.control.info import (
    IterationRecord,
    PhaseCalls,
    PhaseTimer,
    PhaseTimings,
    stop_requested,
    timings_since,
)
from ocskills.control.warm_start import WarmStart, warm_start
from ocskills.core.exceptions import ConfigError, NonFiniteError, ShapeError


def _problem() -> OptimalControlProblem:
    """A random LQ problem (seed 1): T = 20, n_x = 4, n_u = 2."""
    dyn, cost, x0 = random_lq_problem(1)
    return OptimalControlProblem(dyn, cost, x0)


def _plan(T: int, n_x: int, n_u: int, seed: int = 0) -> Plan:
    """A plan with random (seeded) states, controls and gains."""
    rng = np.random.default_rng(seed)
    return Plan(rng.standard_normal((T + 1, n_x)), rng.standard_normal((T, n_u)),
                rng.standard_normal((T, n_u, n_x)), rng.standard_normal((T, n_u)), 1.0, (1.0,),
                True, 1, -np.ones(n_u), np.ones(n_u))


# --------------------------------------------------------------------------------------------
# solve


def test_solve_messages_in_full() -> None:
    problem = _problem()
    with pytest.raises(ConfigError, match=full(
            "problem must be an OptimalControlProblem, got str")):
        solve("problem", ILQGOptions())  # type: ignore[call-overload]
    with pytest.raises(ConfigError, match=full(
            "options must be one of RiccatiOptions, ILQGOptions, AicoOptions (they choose the "
            "planner), got dict")):
        solve(problem, {"max_iter": 3})  # type: ignore[call-overload]


# --------------------------------------------------------------------------------------------
# warm_start


def test_warm_start_forms_and_copies() -> None:
    """None, controls, (X, U) and a plan; the arrays are copies equal to the input (exact)."""
    problem = _problem()
    T, n_x, n_u = problem.T, problem.n_x, problem.n_u
    assert warm_start(problem, None) == WarmStart(None, None, None)
    rng = np.random.default_rng(2)
    U, X = rng.standard_normal((T, n_u)), rng.standard_normal((T + 1, n_x))
    only = warm_start(problem, U)
    assert only.X is None and only.plan is None and only.U is not None
    np.testing.assert_array_equal(only.U, U)
    assert not np.shares_memory(only.U, U)
    pair = warm_start(problem, (X, U))
    assert pair.plan is None and pair.X is not None and pair.U is not None
    np.testing.assert_array_equal(pair.X, X)
    np.testing.assert_array_equal(pair.U, U)
    assert not np.shares_memory(pair.X, X) and not np.shares_memory(pair.U, U)
    plan = _plan(T, n_x, n_u)
    from_plan = warm_start(problem, plan)
    assert from_plan.plan is plan and from_plan.X is not None and from_plan.U is not None
    np.testing.assert_array_equal(from_plan.X, plan.x)
    np.testing.assert_array_equal(from_plan.U, plan.u)
    assert not np.shares_memory(from_plan.X, plan.x)
    assert not np.shares_memory(from_plan.U, plan.u)


def test_warm_start_messages_in_full() -> None:
    problem = _problem()  # T = 20, n_x = 4, n_u = 2
    with pytest.raises(ConfigError, match=full(
            "init must be a Plan, controls U or a pair (X, U); got a tuple of 3 entries")):
        warm_start(problem, (np.zeros((21, 4)), np.zeros((20, 2)), None))  # type: ignore[arg-type]
    with pytest.raises(ShapeError, match=full(
            "init states X must have shape (21, 4), got shape (20, 4)")):
        warm_start(problem, (np.zeros((20, 4)), np.zeros((20, 2))))
    with pytest.raises(ShapeError, match=full(
            "init controls U must have shape (20, 2), got shape (20, 1)")):
        warm_start(problem, (np.zeros((21, 4)), np.zeros((20, 1))))
    with pytest.raises(ShapeError, match=full(
            "init controls U (one row per step of the cost's horizon) must have shape (20, 2), "
            "got shape (19, 2)")):
        warm_start(problem, np.zeros((19, 2)))
    with pytest.raises(ShapeError, match=full(
            "init plan states must have shape (21, 4), got shape (21, 3)")):
        warm_start(problem, _plan(20, 3, 2))
    with pytest.raises(ShapeError, match=full(
            "init plan controls must have shape (20, 2), got shape (20, 1)")):
        warm_start(problem, _plan(20, 4, 1))
    with pytest.raises(ShapeError, match=full(
            "init plan states must have shape (21, 4), got shape (20, 4)")):
        warm_start(problem, _plan(19, 4, 2))  # the plan's horizon checked through its states
    bad = np.zeros((20, 2))
    bad[3, 1] = np.nan
    with pytest.raises(NonFiniteError, match=full(
            "init controls U must be finite (no NaN or inf), found non-finite entries at flat "
            "indices [7]")):
        warm_start(problem, (np.zeros((21, 4)), bad))


# --------------------------------------------------------------------------------------------
# PhaseTimer, timings_since, stop_requested


def test_phase_timer_adds_the_time_since_start_and_counts_calls(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """A fake clock: each phase's seconds are the exact sums of (now - start)."""
    clock = iter([10.0, 10.5, 20.0, 23.0])
    monkeypatch.setattr(info_module.time, "perf_counter", lambda: next(clock))
    timer = PhaseTimer()
    assert timer.timings() == PhaseTimings(0.0, 0.0, 0.0, 0.0)
    assert timer.calls() == PhaseCalls(0, 0, 0, 0)
    timer.add("backward", 9.0)  # now 10.0
    timer.add("backward", 10.25)  # now 10.5
    before = timer.timings()
    timer.add("linearize", 19.0)  # now 20.0
    timer.add("forward", 22.5)  # now 23.0
    assert timer.timings() == PhaseTimings(1.0, 0.0, 1.25, 0.5)
    assert timer.calls() == PhaseCalls(1, 0, 2, 1)
    assert timings_since(timer, before) == PhaseTimings(1.0, 0.0, 0.0, 0.5)
    assert timer.timings().total == 2.75


def test_stop_requested_only_on_true() -> None:
    record = IterationRecord(1, 2.0, 0.0, 1.0, True, PhaseTimings())
    seen: list[IterationRecord] = []

    def answer(value: object) -> object:
        def callback(r: IterationRecord) -> object:
            seen.append(r)
            return value
        return callback

    assert stop_requested(None, record) is False
    assert stop_requested(answer(True), record) is True  # type: ignore[arg-type]
    for value in (None, False, 1, "yes"):
        assert stop_requested(answer(value), record) is False  # type: ignore[arg-type]
    assert seen == [record] * 5
