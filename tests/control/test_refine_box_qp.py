"""refine_box_qp: the active-set guess read off (u0, z0) at its thresholds, and its steps.

Degenerate problems (the unconstrained optimum exactly on a bound, multiplier 0) have two
valid active sets, so the returned masks show which one the guess picked: that is how the
thresholds ``1e-9 (1 + |bound|)`` on ``u0`` and ``1e-10 (1 + max|q| + max|P|)`` on ``z0`` are
seen. Every expected value below is exact (no tolerance) unless stated.
"""

from __future__ import annotations

import numpy as np

from ocskills.control.qp.box_kkt import refine_box_qp
from ocskills.core.types import FloatArray


def _refine(P: float, q: float, lb: float, ub: float, u0: float,
            z0: float) -> tuple[FloatArray, np.ndarray, np.ndarray]:
    out = refine_box_qp(np.array([[P]]), np.array([q]), np.array([lb]), np.array([ub]),
                        np.array([u0]), np.array([z0]))
    assert out is not None
    return out


def _active(P: float, q: float, lb: float, ub: float, u0: float, z0: float) -> str:
    u, lower, upper = _refine(P, q, lb, ub, u0, z0)
    assert u[0] == (lb if lower[0] else ub if upper[0] else -q / P)
    assert not (lower[0] and upper[0])
    return "lower" if lower[0] else "upper" if upper[0] else "free"


def test_position_thresholds_of_the_guess() -> None:
    # optimum -q/P = 3 = lb (degenerate): tol_u = 1e-9 (1 + 3) = 4e-9
    P, q, lb, ub = 2.0, -6.0, 3.0, 10.0
    assert _active(P, q, lb, ub, lb + 0.9 * 4e-9, 0.0) == "lower"
    assert _active(P, q, lb, ub, lb + 1.1 * 4e-9, 0.0) == "free"
    assert _active(P, q, lb, ub, lb + 0.9e-9, 0.0) == "lower"  # 1e-9 scaled, not 1e-9 alone
    # at lb = 0 the threshold is 1e-9, and equality counts as active
    assert _active(2.0, 0.0, 0.0, 1.0, 1e-9, 0.0) == "lower"
    assert _active(2.0, 0.0, 0.0, 1.0, 1.5e-9, 0.0) == "free"
    # the same on the upper side: optimum 3 = ub, tol = 1e-9 (1 + 3)
    P, q, lb, ub = 2.0, -6.0, -10.0, 3.0
    assert _active(P, q, lb, ub, ub - 0.9 * 4e-9, 0.0) == "upper"
    assert _active(P, q, lb, ub, ub - 1.1 * 4e-9, 0.0) == "free"
    assert _active(P, q, lb, ub, ub - 0.9e-9, 0.0) == "upper"
    assert _active(2.0, 0.0, -1.0, 0.0, -1e-9, 0.0) == "upper"
    assert _active(2.0, 0.0, -1.0, 0.0, -1.5e-9, 0.0) == "free"


def test_multiplier_thresholds_of_the_guess() -> None:
    # optimum 0.8 = lb (degenerate), guess u0 in the interior: only z0 decides;
    # tol_z = 1e-10 (1 + max|q| + max|P|) = 1e-10 (1 + 0.4 + 0.5)
    P, q, lb, ub = 0.5, -0.4, 0.8, 5.0
    tol_z = 1e-10 * (1.0 + 0.4 + 0.5)
    assert _active(P, q, lb, ub, 2.0, -1.1 * tol_z) == "lower"
    assert _active(P, q, lb, ub, 2.0, -0.9 * tol_z) == "free"
    assert _active(P, q, lb, ub, 2.0, -tol_z) == "free"  # strict: z0 < -tol_z
    assert _active(P, q, lb, ub, 2.0, 0.0) == "free"
    # upper side: optimum 0.8 = ub
    P, q, lb, ub = 0.5, -0.4, -5.0, 0.8
    assert _active(P, q, lb, ub, 0.0, 1.1 * tol_z) == "upper"
    assert _active(P, q, lb, ub, 0.0, 0.9 * tol_z) == "free"
    assert _active(P, q, lb, ub, 0.0, tol_z) == "free"  # strict: z0 > tol_z


def test_degenerate_points_stay_as_guessed() -> None:
    # a free guess at a degenerate bound stays free (the solve lands on the bound, which is
    # not beyond it), an active guess with multiplier 0 stays active
    assert _active(2.0, -6.0, 3.0, 10.0, 5.0, 0.0) == "free"
    assert _active(2.0, -6.0, 3.0, 10.0, 3.0, 0.0) == "lower"
    assert _active(2.0, -6.0, -10.0, 3.0, 0.0, 0.0) == "free"
    assert _active(2.0, -6.0, -10.0, 3.0, 3.0, 0.0) == "upper"
    # a fixed control (lb = ub) is lower-active only, whatever its multiplier's sign
    for q in (-10.0, 10.0):
        u, lower, upper = _refine(1.0, q, 2.0, 2.0, 2.0, 0.0)
        assert u[0] == 2.0 and lower[0] and not upper[0]
    # an infinite bound is never active
    assert _active(1.0, 0.0, -np.inf, np.inf, 0.0, -1.0) == "free"


def test_wrong_guesses_are_corrected() -> None:
    # each of the four corrections alone: a bound whose multiplier has the wrong sign is
    # freed, a free control beyond a bound becomes active
    assert _active(1.0, -2.0, 0.0, 5.0, 0.0, 0.0) == "free"  # optimum 2 inside, guess lower
    assert _active(1.0, -2.0, -5.0, 4.0, 4.0, 0.0) == "free"  # guess upper
    assert _active(1.0, -7.0, 0.0, 5.0, 1.0, 0.0) == "upper"  # optimum 7 beyond ub
    assert _active(1.0, 3.0, -1.0, 5.0, 1.0, 0.0) == "lower"  # optimum -3 beyond lb
    # two coupled controls: the first guess frees one and clamps the other (exact solution
    # of the reduced system, 1e-15)
    P = np.array([[2.0, 1.0], [1.0, 2.0]])
    q = np.array([-1.0, 6.0])
    lb, ub = np.array([-1.0, -1.0]), np.array([1.0, 1.0])
    out = refine_box_qp(P, q, lb, ub, np.array([-1.0, 0.0]), np.zeros(2))
    assert out is not None
    u, lower, upper = out
    # u_2 = -1 (active), u_1 = (1 - 1 * (-1)) / 2 = 1 -> at ub exactly: free, on the bound
    np.testing.assert_allclose(u, [1.0, -1.0], rtol=0, atol=1e-15)
    assert list(lower) == [False, True] and list(upper) == [False, False]


def test_empty_and_singular_problems() -> None:
    empty = np.zeros(0)
    out = refine_box_qp(np.zeros((0, 0)), empty, empty, empty, empty, empty)
    assert out is not None
    assert all(a.shape == (0,) for a in out)
    # a singular reduced system: no refined solution
    assert refine_box_qp(np.zeros((1, 1)), np.zeros(1), np.array([-1.0]), np.array([1.0]),
                         np.zeros(1), np.zeros(1)) is None
