"""PMP parameters (eq. (8.4), Tables 8.4, 8.7) and the affine-law evaluation: every check.

Written against the survivors of the mutation run (docs/mutation/movement_dmp_splines_pmp.md):
each message in full, each boundary on both sides, each default against the explicit call.
"""

from __future__ import annotations

import dataclasses
import re
from typing import Any

import numpy as np
import pytest

from ocskills.core.exceptions import BoundsError, ConfigError, ShapeError
from ocskills.movement import (
    VIAPOINT_PMP_BOUNDS,
    PlanningMovementPrimitive,
    PmpBounds,
    from_unit_cube,
    pmp_parameter_bounds,
    to_unit_cube,
)
from ocskills.movement.pmp.evaluation import AffineLawEvaluator, expected_affine_policy_cost
from ocskills.movement.pmp.viapoint_cost import ViaPointCost
from ocskills.tasks import make_task


def _bounds(**changes: Any) -> PmpBounds:
    """Table 8.4's bounds with some fields replaced (``replace`` runs the checks again)."""
    return dataclasses.replace(VIAPOINT_PMP_BOUNDS, **changes)


def _sizes_message(goal: str, precision: str, control: str) -> str:
    return re.escape(
        "PmpBounds needs n_q goal bounds, n_x = 2 n_q precision bounds and n_u control cost "
        f"bounds (low and high alike), got goal {goal}, precision {precision}, control cost "
        f"{control}")


def test_pmp_bounds_accept_the_smallest_valid_sizes() -> None:
    """n_q = n_u = 1 (the via-point task) and n_q = 2, n_u = 3 are accepted as given."""
    one = _bounds()
    assert (one.n_q, one.n_x, one.n_u) == (1, 2, 1)
    assert one.duration == (0.05, 0.4)
    two = PmpBounds((0.1, 1.0), (-1.0, -2.0), (1.0, 2.0), (1e-3,) * 4, (1e3,) * 4,
                    (1e-4,) * 3, (1e-2,) * 3)
    assert (two.n_q, two.n_x, two.n_u) == (2, 4, 3)
    lo, hi = pmp_parameter_bounds(two, 2)
    np.testing.assert_array_equal(lo[:3], [0.1, -1.0, -2.0])  # d1, g1 as given
    np.testing.assert_allclose(lo[3:7], np.log(1e-3), rtol=1e-15)  # log R1 lower bounds


@pytest.mark.parametrize(("changes", "sizes"), [
    (dict(goal_high=(2.0, 3.0)), ("1/2", "2/2", "1/1")),
    (dict(precision_high=(1e6,)), ("1/1", "2/1", "1/1")),
    (dict(control_cost_high=(1e-2, 1e-2)), ("1/1", "2/2", "1/2")),
    (dict(precision_low=(1.0, 1.0, 1.0), precision_high=(2.0, 2.0, 2.0)), ("1/1", "3/3", "1/1")),
    (dict(goal_low=(), goal_high=(), precision_low=(), precision_high=()),
     ("0/0", "0/0", "1/1")),
    (dict(control_cost_low=(), control_cost_high=()), ("1/1", "2/2", "0/0")),
])
def test_pmp_bounds_refuse_inconsistent_sizes(changes: dict[str, Any],
                                              sizes: tuple[str, str, str]) -> None:
    """Each size condition alone is enough (one failing condition per case)."""
    with pytest.raises(ConfigError, match="^" + _sizes_message(*sizes) + "$"):
        _bounds(**changes)


@pytest.mark.parametrize(("changes", "message"), [
    (dict(duration=(0.4, 0.05)), "PMP duration bounds must be finite with lower < upper, got "
                                 "[0.4] and [0.05]"),
    (dict(duration=(0.1, 0.1)), "PMP duration bounds must be finite with lower < upper, got "
                                "[0.1] and [0.1]"),
    (dict(duration=(0.1, np.inf)), "PMP duration bounds must be finite with lower < upper, got "
                                   "[0.1] and [inf]"),
    (dict(goal_low=(np.nan,)), "PMP goal bounds must be finite with lower < upper, got [nan] "
                               "and [2.0]"),
    (dict(goal_low=(-np.inf,)), "PMP goal bounds must be finite with lower < upper, got [-inf] "
                                "and [2.0]"),
    (dict(precision_high=(1e6, 1e-6)), "PMP precision bounds must be finite with lower < upper, "
                                       "got [1.0, 1e-06] and [1000000.0, 1e-06]"),
    (dict(control_cost_high=(1e-5,)), "PMP control cost bounds must be finite with lower < "
                                      "upper, got [0.0001] and [1e-05]"),
    (dict(duration=(0.0, 0.4)), "PMP durations must be > 0, got lower bound 0.0"),
    (dict(duration=(-0.1, 0.4)), "PMP durations must be > 0, got lower bound -0.1"),
    (dict(precision_low=(0.0, 1e-6)), "PMP precision and control cost bounds must be > 0 (they "
                                      "are importance factors searched in log space)"),
    (dict(control_cost_low=(0.0,)), "PMP precision and control cost bounds must be > 0 (they "
                                    "are importance factors searched in log space)"),
])
def test_pmp_bounds_refuse_bad_ranges(changes: dict[str, Any], message: str) -> None:
    with pytest.raises(BoundsError, match="^" + re.escape(message) + "$"):
        _bounds(**changes)


def test_pmp_bounds_accept_factor_bounds_below_one() -> None:
    """Lower bounds in (0, 1) are valid (Table 8.4's velocity precision 1e-6, h 1e-4)."""
    b = _bounds(duration=(0.5, 0.9), precision_low=(0.5, 1e-6), control_cost_low=(0.5,),
                control_cost_high=(0.9,))
    assert b.duration[0] == 0.5 and b.precision_low[0] == 0.5


def test_unit_cube_maps_and_checks_the_length() -> None:
    """u = (theta - lo) / (hi - lo) and back, exact to 1e-15; a wrong length named."""
    lo, hi = np.array([0.0, -2.0, 1.0]), np.array([1.0, 2.0, 3.0])
    theta = np.array([0.25, 1.0, 1.5])
    u = to_unit_cube(theta, lo, hi)
    np.testing.assert_allclose(u, [0.25, 0.75, 0.25], rtol=1e-15)
    np.testing.assert_allclose(from_unit_cube(u, lo, hi), theta, rtol=1e-15)
    with pytest.raises(ShapeError, match=r"^theta must have shape \(3,\), got shape \(2,\)$"):
        to_unit_cube(theta[:2], lo, hi)
    with pytest.raises(ShapeError, match=r"^u must have shape \(3,\), got shape \(4,\)$"):
        from_unit_cube(np.zeros(4), lo, hi)
    with pytest.raises(ShapeError, match=r"^u must have shape \(3,\), got shape \(1, 3\)$"):
        from_unit_cube(np.zeros((1, 3)), lo, hi)


def test_theta_size_with_and_without_the_fixed_final_block() -> None:
    """``N (1 + 3 n_q + n_u)`` minus ``1 + n_q`` when ``d^[N], g^[N]`` are fixed (eq. (8.4))."""
    assert ViaPointCost.theta_size(2, 1, 1) == 8  # the via-point task, Table 8.4
    assert ViaPointCost.theta_size(2, 1, 1, fixed_final=True) == 8
    assert ViaPointCost.theta_size(2, 1, 1, fixed_final=False) == 10
    assert ViaPointCost.theta_size(2, 4, 4, fixed_final=False) == 34
    assert ViaPointCost.theta_size(2, 4, 4) == 29  # the 4-link balancer


def _system(seed: int, T: int = 6, n_x: int = 3, n_u: int = 2) -> dict[str, Any]:
    rng = np.random.default_rng(seed)
    return dict(A=np.eye(n_x) + 0.1 * rng.standard_normal((T, n_x, n_x)),
                B=rng.standard_normal((T, n_x, n_u)), c=rng.standard_normal((T, n_x)),
                x0=rng.standard_normal(n_x),
                state_weights=rng.uniform(0.0, 2.0, (T + 1, n_x)),
                x_ref=rng.standard_normal((T + 1, n_x)),
                control_weights=rng.uniform(0.1, 1.0, (T, n_u)))


def test_evaluator_checks_the_weights_and_x0() -> None:
    s = _system(0)
    wide = dict(s, state_weights=np.ones((7, 4)))
    with pytest.raises(ShapeError,
                       match=r"^state_weights must have shape \(7, 3\), got shape \(7, 4\)$"):
        AffineLawEvaluator(**wide)
    with pytest.raises(ShapeError,
                       match=r"^control_weights must have shape \(6, 2\), got shape \(6, 3\)$"):
        AffineLawEvaluator(**dict(s, control_weights=np.ones((6, 3))))
    with pytest.raises(ShapeError, match=r"^x0 must have shape \(3,\), got shape \(2,\)$"):
        AffineLawEvaluator(**dict(s, x0=np.zeros(2)))


def test_evaluator_default_is_the_noise_free_cost() -> None:
    """``expected_cost(K, k)`` without ``control_std`` is the deterministic cost (seed 1, 1e-12)."""
    s = _system(1)
    rng = np.random.default_rng(2)
    K, k = 0.3 * rng.standard_normal((6, 2, 3)), rng.standard_normal((6, 2))
    ev = AffineLawEvaluator(**s)
    costs, _ = ev.rollout_costs(K, k, np.zeros((1, 6, 2)))
    assert ev.expected_cost(K, k) == pytest.approx(costs[0], rel=1e-12)
    assert ev.expected_cost(K, k) == pytest.approx(ev.expected_cost(K, k, 0.0), rel=0)
    assert ev.expected_cost(K, k, 1.0) > ev.expected_cost(K, k) + 1e-3
    assert expected_affine_policy_cost(K=K, k=k, **s) == pytest.approx(costs[0], rel=1e-12)


def test_pmp_copies_change_only_the_named_part() -> None:
    """with_start / with_dynamics keep every other setting (no planning needed)."""
    task = make_task("viapoint-1d")
    pmp = PlanningMovementPrimitive(task.dynamics, [0.0, 0.0], [1.0], horizon=50,
                                    running_state_cost=False, check_bounds=False)
    moved = pmp.with_start([0.2, -0.1])
    np.testing.assert_array_equal(moved.x0, [0.2, -0.1])
    assert moved.dynamics is pmp.dynamics and moved.target.tolist() == [1.0]
    assert (moved.horizon, moved.running_state_cost, moved.check_bounds) == (50, False, False)
    other = make_task("viapoint-1d").dynamics
    swapped = pmp.with_dynamics(other)
    assert swapped.dynamics is other and swapped.dynamics is not pmp.dynamics
    np.testing.assert_array_equal(swapped.x0, pmp.x0)


def test_shift_via_points_moves_every_free_via_point() -> None:
    """N = 3, n_q = 2: both free via-points move by the offset, nothing else (exact; seed 5)."""
    from ocskills.movement import pmp_factors, pmp_theta_size, shift_via_points

    size = pmp_theta_size(3, 2, 1)  # 2 blocks of 1 + 3 n_q + n_u = 8, then r^[3], h^[3]
    assert size == 21
    theta = np.random.default_rng(5).uniform(-1.0, 1.0, size)
    shifted = shift_via_points(theta, [0.25, -0.5], 3, 2, 1)
    before, after = pmp_factors(theta, 3, 2, 1), pmp_factors(shifted, 3, 2, 1)
    np.testing.assert_allclose(after["goals"], before["goals"] + [0.25, -0.5], rtol=0,
                               atol=1e-15)
    moved = np.zeros(size, dtype=bool)
    moved[[1, 2, 9, 10]] = True  # g^[1] and g^[2]
    np.testing.assert_array_equal(shifted[~moved], theta[~moved])
    assert shift_via_points(theta[:8], 0.25, 2, 1, 1)[1] == theta[1] + 0.25  # scalar, n_q = 1
    with pytest.raises(ShapeError, match=r"^theta must have shape \(21,\), got shape \(20,\)$"):
        shift_via_points(theta[:-1], [0.25, -0.5], 3, 2, 1)
    with pytest.raises(ShapeError, match=r"^offset must have shape \(2,\), got shape \(3,\)$"):
        shift_via_points(theta, [0.25, -0.5, 0.0], 3, 2, 1)
    with pytest.raises(ShapeError, match=r"^offset must be numeric"):
        shift_via_points(theta[:8], "0.25", 2, 1, 1)  # text is not an offset (was accepted)


def test_pmp_copies_keep_every_setting() -> None:
    """with_target / with_start copy dt, N, bounds, limits and check_bounds (no planning)."""
    task = make_task("viapoint-1d")
    bounds = _bounds(duration=(0.02, 0.3))
    pmp = PlanningMovementPrimitive(task.dynamics, [0.0, 0.0], [1.0], horizon=40, dt=0.0125,
                                    n_phases=3, bounds=bounds, u_low=[-7.0], u_high=[8.0],
                                    x_low=[-3.0, -np.inf], x_high=[2.0, np.inf])
    assert pmp.dt != task.dynamics.dt
    for copy in (pmp.with_target([0.5]), pmp.with_start([0.1, 0.0])):
        assert (copy.dt, copy.n_phases, copy.bounds, copy.check_bounds) == (0.0125, 3, bounds,
                                                                           True)
        assert copy.horizon == 40 and copy.theta_size == pmp.theta_size
        np.testing.assert_array_equal(copy.lower, pmp.lower)
        for name in ("u_low", "u_high", "x_low", "x_high"):
            np.testing.assert_array_equal(getattr(copy, name), getattr(pmp, name), err_msg=name)
    assert pmp.with_target([0.5]).target.tolist() == [0.5]


def test_to_theta_of_three_phases_keeps_the_middle_block() -> None:
    """With N = 3 only the last block loses ``d^[N], g^[N]`` (eq. (8.4); 1e-14; seed 6)."""
    rng = np.random.default_rng(6)
    g = rng.standard_normal((3, 1))
    r, h = rng.uniform(-1, 2, (3, 2)), rng.uniform(-3, -1, (3, 1))
    cost = ViaPointCost(g, np.exp(r), np.exp(h), [0.1, 0.15], 0.01, 50)
    blocks = [np.concatenate([[d], g[i], r[i], h[i]]) for i, d in enumerate([0.1, 0.15])]
    expected = np.concatenate(blocks + [r[2], h[2]])
    np.testing.assert_allclose(cost.to_theta(), expected, rtol=1e-14)
    again = ViaPointCost.from_theta(expected, n_q=1, n_u=1, dt=0.01, horizon=50, final_goal=g[2])
    np.testing.assert_allclose(again.state_weights, cost.state_weights, rtol=1e-14)


def test_pmp_constructor_checks_each_argument_in_full() -> None:
    """Sizes, horizon, dt, x0, target and the AICO settings: each bad value named (no planning)."""
    from ocskills.control import AicoOptions

    task = make_task("viapoint-1d")
    dyn, args = task.dynamics, (task.dynamics, [0.0, 0.0], [1.0])
    two_controls = PmpBounds((0.05, 0.4), (-2.0,), (2.0,), (1.0, 1e-6), (1e6, 1e4),
                             (1e-4, 1e-4), (1e-2, 1e-2))
    with pytest.raises(ConfigError, match=r"^the PMP bounds are for n_x = 2, n_u = 2, but the "
                                          r"dynamics have n_x = 2, n_u = 1$"):
        PlanningMovementPrimitive(*args, horizon=50, bounds=two_controls)
    assert PlanningMovementPrimitive(*args, horizon=1).horizon == 1
    for horizon in (0, 2.5, True):
        with pytest.raises(ConfigError,
                           match=rf"^horizon must be a positive integer, got {horizon!r}$"):
            PlanningMovementPrimitive(*args, horizon=horizon)  # type: ignore[arg-type]
    for dt in (0.0, -0.01, np.inf):
        with pytest.raises(ConfigError,
                           match=rf"^dt must be a positive time step \[s\], got {dt!r}$"):
            PlanningMovementPrimitive(*args, horizon=50, dt=dt)
    assert PlanningMovementPrimitive(*args, horizon=50, dt=0.02).dt == 0.02 != dyn.dt
    with pytest.raises(ShapeError, match=r"^x0 must have shape \(2,\), got shape \(3,\)$"):
        PlanningMovementPrimitive(dyn, [0.0, 0.0, 0.0], [1.0], horizon=50)
    with pytest.raises(ShapeError, match=r"^target must have shape \(1,\), got shape \(2,\)$"):
        PlanningMovementPrimitive(dyn, [0.0, 0.0], [1.0, 2.0], horizon=50)
    with pytest.raises(ConfigError,
                       match=r"^pass AICO's settings either as options or as aico_options$"):
        PlanningMovementPrimitive(*args, horizon=50, options=AicoOptions(), aico_options={})
    with pytest.raises(ConfigError, match=r"^options must be AicoOptions, got dict$"):
        PlanningMovementPrimitive(*args, horizon=50, options={"eta": 1.0})  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match=re.escape("AICO options ['U_init', 'X_init'] are set "
                                                    "by the PMP; pass x0/target/limits")):
        PlanningMovementPrimitive(*args, horizon=50, aico_options={"X_init": 0, "U_init": 0})
    typed = AicoOptions(tol=1e-7)
    assert PlanningMovementPrimitive(*args, horizon=50, options=typed).options is typed


def test_pmp_state_limits_from_arguments_and_aico_options_combine() -> None:
    """``x_low``/``x_high`` as arguments survive ``aico_options``; as keys they replace them."""
    task = make_task("viapoint-1d")
    args = (task.dynamics, [0.0, 0.0], [1.0])
    low, high = [-1.0, -np.inf], [0.5, np.inf]
    both = PlanningMovementPrimitive(*args, horizon=50, x_low=low, x_high=high,
                                     aico_options={"tol": 1e-7})
    assert (both.x_low, both.x_high, both.options.tol) == (low, high, 1e-7)
    keyed = PlanningMovementPrimitive(*args, horizon=50, aico_options={"x_low": low})
    assert (keyed.x_low, keyed.x_high) == (low, None)


def test_pmp_plans_from_the_direct_path_with_its_limits(monkeypatch: pytest.MonkeyPatch) -> None:
    """plan_cost hands AICO the straight line through the via-points (ch. 8.2.5), zero
    controls and the control limits; a cost of another size is refused in full."""
    import ocskills.movement.pmp.primitive as primitive
    from ocskills.movement import viapoint_handset_theta
    from ocskills.movement.pmp.viapoint_cost import straight_line_initialization

    task = make_task("viapoint-1d")
    pmp = PlanningMovementPrimitive(task.dynamics, [0.0, 0.0], [1.0], horizon=50,
                                    u_low=[-7.0], u_high=[8.0], running_state_cost=False)
    cost = pmp.cost(viapoint_handset_theta(task))
    assert cost.running_state_cost is False
    seen: dict[str, Any] = {}
    monkeypatch.setattr(primitive, "solve", lambda problem, options, init: seen.update(
        problem=problem, init=init))
    pmp.plan_cost(cost)
    X_init, U_init = seen["init"]
    np.testing.assert_array_equal(X_init, straight_line_initialization([0.0, 0.0], cost))
    np.testing.assert_array_equal(U_init, np.zeros((50, 1)))
    np.testing.assert_array_equal(seen["problem"].u_low, [-7.0])
    np.testing.assert_array_equal(seen["problem"].u_high, [8.0])
    short = ViaPointCost([[0.0], [1.0]], np.ones((2, 2)), np.ones((2, 1)), [0.2], 0.01, 40)
    wide = ViaPointCost([[0.0], [1.0]], np.ones((2, 2)), np.ones((2, 2)), [0.2], 0.01, 50)
    for other, sizes in ((short, "T = 40, n_x = 2, n_u = 1"), (wide, "T = 50, n_x = 2, n_u = 2")):
        with pytest.raises(ConfigError, match=rf"^the cost is for {sizes}; the PMP plans T = 50, "
                                              r"n_x = 2, n_u = 1$"):
            pmp.plan_cost(other)


def test_viapoint_encodings_check_their_arguments() -> None:
    """The hand-set velocity precision must be > 0; the exact encoding needs 2 <= v <= T - 2."""
    from ocskills.movement import viapoint_handset_theta, viapoint_lqg_cost
    from ocskills.tasks.viapoint import ViaPointTask

    task = make_task("viapoint-1d")
    for bad in (0.0, -1.0, np.inf):
        with pytest.raises(ConfigError,
                           match=rf"^velocity_precision must be > 0, got {re.escape(repr(bad))}$"):
            viapoint_handset_theta(task, bad)
    for v in (2, 48):  # T = 50: the smallest and largest via steps with four non-empty phases
        assert viapoint_lqg_cost(ViaPointTask(via_time=v * 0.01)).phases.ends.tolist() == [
            v - 1, v, 49, 50]
    for v in (1, 49):
        with pytest.raises(ConfigError, match=rf"^the exact via-point encoding needs 2 <= via "
                                              rf"step <= T - 2, got via step {v} with T = 50$"):
            viapoint_lqg_cost(ViaPointTask(via_time=v * 0.01))
