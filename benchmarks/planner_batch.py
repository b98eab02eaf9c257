r"""Batch mode of the planner benchmark: a policy search's candidate batch of PMP plans.

The policy search of ``ch8-balance4`` plans one AICO solve per candidate ``theta`` (ch. 8.3.2:
the 4-link balancer after a push of ``F = 25 N s``, planning step 20 ms, ``T = 250``, 15 sweeps,
torque and joint limits, the guard of :class:`~ocskills.experiments.ch08_pmp.balance4.policies.
Balance4Pmp`). This module plans the same seeded batch of candidates (uniform in the parameter
box) on the compiled path (the default) and on the numpy reference path and reports plans per
second of each and the largest state difference of their plans.
"""

from __future__ import annotations

import dataclasses
import statistics
import time
from dataclasses import dataclass

import numpy as np

from ocskills.control.dynamics.compiled_dynamics import compiled_dynamics
from ocskills.control.plan import Plan
from ocskills.core.types import FloatArray
from ocskills.experiments.ch08_pmp.balance4.policies import Balance4Pmp, make_balance_task
from ocskills.movement.pmp.failures import PLAN_FAILURES
from ocskills.movement.pmp.primitive import PlanningMovementPrimitive


@dataclass(frozen=True)
class BatchResult:
    """Plans per second of one candidate batch on both paths."""

    candidates: int
    horizon: int
    compiled_plans_per_s: float
    reference_plans_per_s: float
    speedup: float  # compiled / reference plans per second
    failed: int  # candidates without a plan (the same on both paths)
    max_state_difference: float  # [rad, rad/s] between the two paths' plans
    repeats: int


def _primitive(pmp: Balance4Pmp, compiled: bool) -> PlanningMovementPrimitive:
    """The candidate planner of ``pmp`` with AICO on the compiled or the reference path."""
    p = pmp.primitive
    return PlanningMovementPrimitive(
        p.dynamics, p.x0, p.target, horizon=p.horizon, dt=p.dt, n_phases=p.n_phases,
        bounds=p.bounds, u_low=p.u_low, u_high=p.u_high, x_low=p.x_low, x_high=p.x_high,
        options=dataclasses.replace(p.options, compiled=compiled),
        running_state_cost=p.running_state_cost)


def _plan_all(primitive: PlanningMovementPrimitive, thetas: FloatArray) -> list[Plan | None]:
    plans: list[Plan | None] = []
    for theta in thetas:
        try:
            with np.errstate(all="ignore"):
                plans.append(primitive.plan(theta))
        except PLAN_FAILURES:
            plans.append(None)
    return plans


def run_batch(candidates: int, repeats: int, seed: int = 0) -> BatchResult:
    """Plan ``candidates`` seeded PMP candidates ``repeats`` times on each path (interleaved)."""
    pmp = Balance4Pmp(make_balance_task({}))
    rng = np.random.default_rng(seed)
    thetas = np.array([pmp.primitive.from_unit(u)
                       for u in rng.uniform(size=(candidates, pmp.dim))])
    paths = {True: _primitive(pmp, True), False: _primitive(pmp, False)}
    lin = compiled_dynamics(pmp.primitive.dynamics)
    if lin is not None:  # compile (or load) the C Jacobians before timing
        lin.compile_c()
    _plan_all(paths[True], thetas[:1])  # warm-up (the kernels load from numba's cache)
    _plan_all(paths[False], thetas[:1])
    seconds: dict[bool, list[float]] = {True: [], False: []}
    plans: dict[bool, list[Plan | None]] = {}
    for _ in range(max(1, repeats)):
        for compiled, primitive in paths.items():
            start = time.perf_counter()
            plans[compiled] = _plan_all(primitive, thetas)
            seconds[compiled].append(time.perf_counter() - start)
    pairs = list(zip(plans[True], plans[False], strict=True))
    both = [(a, b) for a, b in pairs if a is not None and b is not None]
    diff = max((float(np.max(np.abs(a.x - b.x))) for a, b in both), default=0.0)
    failed = sum(a is None or b is None for a, b in pairs)
    fast = candidates / statistics.median(seconds[True])
    ref = candidates / statistics.median(seconds[False])
    return BatchResult(candidates, pmp.horizon, fast, ref, fast / ref, failed, diff,
                       max(1, repeats))


def format_batch(result: BatchResult) -> str:
    """Two lines: the batch and its plans per second on both paths."""
    return (f"PMP candidate batch (ch8-balance4, T = {result.horizon}, AICO 15 sweeps): "
            f"{result.candidates} candidates, median of {result.repeats} run(s)\n"
            f"plans/s compiled {result.compiled_plans_per_s:.2f}, reference "
            f"{result.reference_plans_per_s:.2f}, speed-up {result.speedup:.2f}x; "
            f"{result.failed} without a plan; plans differ by at most "
            f"{result.max_state_difference:.1e} in the state")
