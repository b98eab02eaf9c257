"""AICO's divergence guard: what each sweep is told and what the plan records.

Stub steps check the arguments :func:`proximal_iterations` passes (``first``, ``lam``, the sweep
index) and what the hook receives; a real restart (a linear system whose ``step`` returns NaN
beyond ``|x| > 2``) checks that the guard options reach the iteration and the whole
:class:`~ocskills.control.aico.info.GuardInfo` record. Deterministic (no random numbers);
lambdas compared exactly (they are products of powers of the factor, exact in binary for 2,
and the same operations as the code for 10).
"""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np
import pytest

from ocskills.control.aico.driver import solve_aico
from ocskills.control.aico.guard import Iterate, proximal_iterations, settled
from ocskills.control.aico.options import AicoOptions
from ocskills.control.costs.quadratic_cost import QuadraticCost
from ocskills.control.dynamics.linear_dynamics import LinearDynamics
from ocskills.control.info import IterationRecord
from ocskills.control.problem import OptimalControlProblem
from ocskills.core.exceptions import DivergenceError, SolverError


def _iterate(L: float) -> Iterate:
    z = np.zeros((1, 1))
    return Iterate(np.zeros((2, 1)), z, z, np.zeros((1, 1, 1)), L, None, np.zeros((1, 1, 1)))


def test_guard_tells_each_sweep_whether_it_is_the_first_and_its_index() -> None:
    """``first`` until a sweep is accepted (a failed first sweep keeps it), then never again;
    indices continue from ``sweeps_before``; an equal ``L`` is accepted (``<=``)."""
    calls: list[tuple[bool, float, int]] = []
    hooked: list[tuple[int, float, float, bool]] = []

    def step(state: Iterate, first: bool, lam: float, index: int) -> Iterate:
        calls.append((first, lam, index))
        if index == 3:
            raise SolverError("first sweep fails")
        return _iterate(state.L)  # never lowers L: accepted only because of "<="

    def hook(index: int, L: float, lam: float, accepted: bool) -> bool:
        hooked.append((index, L, lam, accepted))
        return False

    run = proximal_iterations(step, _iterate(2.0), max_iter=4, proximal_weight=1.0, tol=-1.0,
                              sweeps_before=3, hook=hook)
    assert calls == [(True, 1.0, 3), (True, 10.0, 4), (False, 1.0, 5), (False, 0.1, 6)]
    assert (run.accepted, run.rejected, run.sweeps) == (3, 1, 7)
    assert run.history == [2.0, 2.0, 2.0, 2.0]
    assert run.stop_reason == "max_iterations" and not run.converged
    index, L, lam, accepted = hooked[0]
    assert (index, lam) == (4, 1.0) and math.isnan(L) and accepted is False
    assert hooked[1:] == [(5, 2.0, 10.0, True), (6, 2.0, 1.0, True), (7, 2.0, 0.1, True)]


def test_guard_overflow_after_an_accepted_sweep_is_a_stop_reason() -> None:
    """One accepted sweep, then failures: lambda 0.1, 1, 10, 100 > max_weight stops."""

    def step(state: Iterate, first: bool, lam: float, index: int) -> Iterate:
        if not first:
            raise DivergenceError("diverged")
        return _iterate(1.0)

    run = proximal_iterations(step, _iterate(2.0), max_iter=50, proximal_weight=1.0, tol=1e-6,
                              max_weight=50.0)
    assert run.stop_reason == "proximal_weight_overflow"
    assert (run.accepted, run.rejected, run.sweeps, run.lam) == (1, 3, 4, 100.0)


class NanDynamics(LinearDynamics):
    """A double integrator that returns NaN beyond ``|x| > 2`` (plain AICO overshoots there)."""

    def step(self, x: Any, u: Any) -> np.ndarray:
        out = super().step(x, u)
        return np.where(np.abs(out) > 2.0, np.nan, out)


def restart(**options: Any) -> tuple[Any, list[IterationRecord]]:
    dyn = NanDynamics(np.array([[1.0, 0.1], [0.0, 1.0]]), np.array([[0.0], [0.1]]))
    cost = QuadraticCost(np.eye(2), 1e-3 * np.eye(1), 10, x_ref=np.array([5.0, 0.0]))
    records: list[IterationRecord] = []
    opts = AicoOptions(simulate="nonlinear", guard="on_failure", max_iter=8, **options)

    def callback(record: IterationRecord) -> bool:
        records.append(record)
        return False

    plan = solve_aico(OptimalControlProblem(dyn, cost, np.zeros(2)), opts, callback=callback)
    return plan, records


@pytest.mark.parametrize(("options", "lams", "accepted", "final"), [
    ({}, [1.0, 0.1, 0.01, 1.0, 0.1, 1.0, 0.1, 1.0], [1, 1, 0, 1, 0, 1, 0, 1], 0.1),
    ({"proximal_factor": 2.0}, [1.0, 0.5, 0.25, 0.125, 0.0625, 1.0, 0.5, 0.25],
     [1, 1, 1, 1, 0, 1, 1, 0], 1.0),
    ({"min_proximal_ratio": 0.5}, [1.0, 0.0] * 4, [1, 0] * 4, 1.0),
])
def test_guard_restart_record_and_options(options: dict[str, float], lams: list[float],
                                          accepted: list[int], final: float) -> None:
    """The plain run fails in its first sweep; the guarded run continues the sweep count,
    follows the lambda schedule of the options and records everything in ``GuardInfo``."""
    plan, records = restart(**options)
    g = plan.info.guard
    assert [r.iteration for r in records] == list(range(2, 10))
    assert [r.regularization for r in records] == lams
    assert [int(r.accepted) for r in records] == accepted
    assert all(math.isnan(r.cost) for r in records if not r.accepted)
    assert g.mode == "on_failure" and g.restarted
    assert g.reason is not None and g.reason.startswith(
        "DivergenceError: AICO iteration diverged: the simulated state at step 1 is")
    assert g.unguarded_iterations == 1 and len(g.unguarded_history) == 1
    assert g.unguarded_history[0] == pytest.approx(275.0, rel=1e-12)  # L of x = 0, U = 0
    assert (g.accepted, g.rejected) == (sum(accepted), len(accepted) - sum(accepted))
    assert g.proximal_weight == final
    assert plan.iterations == 9 and plan.info.stop_reason == "max_iterations"
    assert len(plan.cost_history) == sum(accepted) + 1
    assert np.all(np.diff(plan.cost_history) <= 0)  # accepted sweeps never increase L


def test_max_proximal_weight_reaches_the_guard() -> None:
    """Unstable system, prohibitive control cost: lambda 1, 10 fail, 100 > 50 gives up."""
    dyn = LinearDynamics(5.0 * np.eye(2), np.array([[1.0], [0.0]]))
    cost = QuadraticCost(1e-12 * np.eye(2), 1e12 * np.eye(1), 30)
    problem = OptimalControlProblem(dyn, cost, np.ones(2))
    message = ("AICO diverged and no sweep of the Levenberg-Marquardt guard was accepted "
               "(2 sweeps, last proximal weight 1.0e+02); last failure: AICO iteration "
               "diverged: the simulated state at step 15 is non-finite or exceeds 1e+10; try "
               "a learning rate eta < 1, a better initial trajectory or larger control costs")
    with pytest.raises(DivergenceError, match="^" + re.escape(message) + "$"):
        solve_aico(problem, AicoOptions(guard="always", max_proximal_weight=50.0))


def test_guard_converges_on_the_second_accepted_sweep_at_lambda_equal_to_the_weight() -> None:
    """Constant ``L``: the first accepted sweep never converges, the next one does, also when
    its lambda equals ``proximal_weight`` after a rejection (``lam <= proximal_weight``)."""

    def constant(state: Iterate, first: bool, lam: float, index: int) -> Iterate:
        return _iterate(1.0)

    run = proximal_iterations(constant, _iterate(1.0), max_iter=10, proximal_weight=1.0,
                              tol=1e-6)
    assert (run.converged, run.stop_reason, run.sweeps, run.accepted) == (
        True, "relative_change", 2, 2)
    lams: list[float] = []

    def fails_once(state: Iterate, first: bool, lam: float, index: int) -> Iterate:
        lams.append(lam)
        if index == 1:
            raise SolverError("singular")
        return _iterate(1.0)

    run = proximal_iterations(fails_once, _iterate(1.0), max_iter=10, proximal_weight=2.0,
                              tol=1e-6)
    assert lams == [2.0, 0.2, 2.0]  # accepted -> 0.2, rejected -> max(2, 2), accepted
    assert (run.converged, run.sweeps, run.accepted, run.rejected) == (True, 3, 2, 1)


def test_guard_min_ratio_is_relative_to_the_weight() -> None:
    """With ``proximal_weight = 100``: 100, 10, 1, 0.1, 0.01 (= 1e-4 * 100), then 0."""
    lams: list[float] = []

    def better(state: Iterate, first: bool, lam: float, index: int) -> Iterate:
        lams.append(lam)
        return _iterate(0.5 * state.L)

    proximal_iterations(better, _iterate(1.0), max_iter=7, proximal_weight=100.0, tol=0.0)
    np.testing.assert_allclose(lams, [100.0, 10.0, 1.0, 0.1, 0.01, 0.0, 0.0], rtol=1e-12)


def test_hook_stops_the_guard_after_a_rejected_sweep() -> None:
    def step(state: Iterate, first: bool, lam: float, index: int) -> Iterate:
        if not first:
            raise DivergenceError("diverged")
        return _iterate(1.0)

    def hook(index: int, L: float, lam: float, accepted: bool) -> bool:
        return not accepted

    run = proximal_iterations(step, _iterate(2.0), max_iter=50, proximal_weight=1.0, tol=1e-6,
                              hook=hook)
    assert isinstance(run.state, Iterate)
    assert (run.stop_reason, run.accepted, run.rejected, run.sweeps) == ("callback", 1, 1, 2)


def test_settled_at_equality() -> None:
    """``|L - L_prev| <= tol max(|L_prev|, 1e-12)``: equality counts (exact in binary)."""
    assert settled(1.5, 1.0, 0.5) and settled(0.5, 1.0, 0.5) and not settled(1.5, 1.0, 0.25)
