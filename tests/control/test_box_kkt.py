"""KKT residuals of a box QP (:func:`~ocskills.control.qp.box_kkt.box_kkt`) by their definition.

Written against the surviving mutants of ``make mutation`` on ``control/qp``
(``docs/mutation/control_ilqg_qp.md``): the residuals are compared with a per-index
transcription of the KKT conditions on candidates that violate each of them.
"""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.control.qp.box_kkt import box_kkt
from ocskills.core.types import BoolArray, FloatArray


def _plain_kkt(P: FloatArray, q: FloatArray, lb: FloatArray, ub: FloatArray, u: FloatArray,
               lower: BoolArray, upper: BoolArray) -> tuple[list[float], float, float, float,
                                                             float]:
    """The residuals index by index (qpsolvers' sign convention, module docstring)."""
    m = len(u)
    g = [float(P[i] @ u + q[i]) for i in range(m)]
    z = [-g[i] if lower[i] or upper[i] else 0.0 for i in range(m)]
    stat = max([abs(g[i] + z[i]) for i in range(m)], default=0.0)
    primal = max([0.0] + [lb[i] - u[i] for i in range(m)] + [u[i] - ub[i] for i in range(m)])
    dual = 0.0
    comp = 0.0
    for i in range(m):
        if lb[i] != ub[i]:  # a fixed control's multiplier may have either sign
            if lower[i]:
                dual = max(dual, z[i])  # z <= 0 at a lower bound
            if upper[i]:
                dual = max(dual, -z[i])  # z >= 0 at an upper bound
        gap = max(abs(u[i] - lb[i]) if lower[i] else 0.0, abs(ub[i] - u[i]) if upper[i] else 0.0)
        comp = max(comp, abs(z[i]) * gap)
    return z, stat, primal, dual, comp


@pytest.mark.parametrize("seed", range(6))
def test_residuals_equal_the_kkt_conditions(seed: int) -> None:
    """Random candidates inside and outside positive bounds, active sets of every kind (1e-12)."""
    rng = np.random.default_rng(seed)
    m = 6
    M = rng.standard_normal((m, m))
    P = M @ M.T + 0.1 * np.eye(m)
    q = rng.standard_normal(m)
    lb = rng.uniform(0.2, 1.0, m)  # positive bounds: lb - u and lb + u differ
    ub = lb + rng.uniform(0.5, 1.5, m)
    ub[0] = lb[0]  # a fixed control
    u = rng.uniform(lb.min() - 0.3, ub.max() + 0.3, m)  # some outside the box
    lb[1], ub[2] = -np.inf, np.inf
    u[1] = ub[1] - 0.05
    kind = rng.integers(0, 3, m)  # 0 free, 1 lower, 2 upper
    lower, upper = (kind == 1) & np.isfinite(lb), (kind == 2) & np.isfinite(ub)
    lower[0] = upper[0] = True
    z, stat, primal, dual, comp = box_kkt(P, q, lb, ub, u, lower, upper)
    z_ref, *ref = _plain_kkt(P, q, lb, ub, u, lower, upper)
    np.testing.assert_allclose(z, z_ref, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose([stat, primal, dual, comp], ref, rtol=1e-12, atol=1e-14)


def test_each_residual_on_a_hand_made_problem() -> None:
    """P = I, q = (-3, 0.5), 0.5 <= u_1 <= 2, 1 <= u_2 <= 3: the optimum is (2, 1)."""
    P, q = np.eye(2), np.array([-3.0, 0.5])
    lb, ub = np.array([0.5, 1.0]), np.array([2.0, 3.0])
    at_hi, at_lo = np.array([True, False]), np.array([False, True])
    z, stat, primal, dual, comp = box_kkt(P, q, lb, ub, np.array([2.0, 1.0]), at_lo, at_hi)
    np.testing.assert_array_equal(z, [1.0, -1.5])  # -(P u + q) on the active set, exact
    assert (stat, primal, dual, comp) == (0.0, 0.0, 0.0, 0.0)
    # off the bounds by 0.2 (u_2 above its lower bound) or 0.1 (u_1 below its upper one):
    # complementarity is |z| times the gap (1e-15)
    _, _, primal, _, comp = box_kkt(P, q, lb, ub, np.array([2.0, 1.2]), at_lo, at_hi)
    assert primal == 0.0 and comp == pytest.approx(1.7 * 0.2, abs=1e-15)
    _, _, _, _, comp = box_kkt(P, q, lb, ub, np.array([1.9, 1.0]), at_lo, at_hi)
    assert comp == pytest.approx(1.1 * 0.1, abs=1e-15)
    # outside the box by 0.25 (above u_1's upper bound) and 0.5 (below u_2's lower one)
    _, _, primal, _, _ = box_kkt(P, q, lb, ub, np.array([2.25, 0.5]), at_lo, at_hi)
    assert primal == pytest.approx(0.5, abs=1e-15)
    # the wrong active set: u_2 called upper-active has a multiplier of the wrong sign
    both_hi = np.array([True, True])
    _, _, _, dual, _ = box_kkt(P, q, lb, ub, np.array([2.0, 1.0]), ~both_hi, both_hi)
    assert dual == pytest.approx(1.5, abs=1e-15)


def test_an_empty_problem_has_zero_residuals() -> None:
    empty = np.zeros(0)
    none = np.zeros(0, dtype=bool)
    z, *residuals = box_kkt(np.zeros((0, 0)), empty, empty, empty, empty, none, none)
    assert z.shape == (0,) and residuals == [0.0, 0.0, 0.0, 0.0]
