"""The step-by-step forward pass and open-loop rollout of iLQG on tiny numpy dynamics.

Dynamics without a ``step_function`` get no compiled fast path, so ``forward_pass`` and
``rollout_open_loop`` run their protocol loops (``_forward_pass_steps``,
``_rollout_open_loop_steps``). The truth is the roll-out by hand: ``x_{t+1} = A x + B u`` with
``u = clip(u_bar + alpha k + K (x_new - x_bar), lo, hi)`` (Tassa, Mansard & Todorov 2014, eq. (4)
with the clamping of their Algorithm 2). Written against the survivors of ``make mutation``
(``docs/mutation/control_ilqg_qp.md``, session 10b).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from ocskills.control.ilqg.forward import forward_pass, rollout_open_loop
from ocskills.core.exceptions import DivergenceError

T, NX, NU = 5, 3, 2


class Linear:
    """``x_{t+1} = A x + B u`` (single point or batch), recording the shapes ``step`` saw.

    With ``limit`` set, ``step`` raises :class:`DivergenceError` when any next state exceeds it
    in magnitude (for a batch: when any of the batch does).
    """

    def __init__(self, A: np.ndarray, B: np.ndarray, limit: float = np.inf) -> None:
        self.A, self.B, self.limit = A, B, limit
        self.calls: list[tuple[int, ...]] = []

    n_x = property(lambda self: int(self.A.shape[0]))
    n_u = property(lambda self: int(self.B.shape[1]))
    dt = property(lambda self: 0.1)

    def step(self, x: Any, u: Any) -> np.ndarray:
        x, u = np.asarray(x, dtype=float), np.asarray(u, dtype=float)
        self.calls.append(x.shape)
        nxt = x @ self.A.T + u @ self.B.T
        if np.any(np.abs(nxt) > self.limit):
            raise DivergenceError(f"state beyond {self.limit}")
        return nxt

    def jacobians(self, x: Any, u: Any) -> tuple[np.ndarray, np.ndarray]:
        return self.A, self.B


def _by_hand(dyn: Linear, X: np.ndarray, U: np.ndarray, k: np.ndarray, K: np.ndarray,
             alpha: float, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One closed-loop roll-out, scalar loop over time (no divergence)."""
    xs, us = [X[0].copy()], []
    for t in range(U.shape[0]):
        u = np.clip(U[t] + alpha * k[t] + K[t] @ (xs[t] - X[t]), lo, hi)
        us.append(u)
        xs.append(dyn.A @ xs[t] + dyn.B @ u)
    return np.array(xs), np.array(us)


def _problem(seed: int = 3) -> tuple[Linear, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Random non-square system; nominal X, U not a rollout of it (so ``x_new - x_bar`` matters)."""
    rng = np.random.default_rng(seed)
    dyn = Linear(rng.normal(scale=0.6, size=(NX, NX)), rng.normal(size=(NX, NU)))
    return (dyn, rng.normal(size=(T + 1, NX)), rng.normal(size=(T, NU)),
            rng.normal(size=(T, NU)), rng.normal(scale=0.5, size=(T, NU, NX)))


def test_line_search_rollouts_equal_the_roll_out_by_hand() -> None:
    """Three step sizes at once, one bound active on some steps (seed 3, 1e-12)."""
    dyn, X, U, k, K = _problem()
    alphas = np.array([1.0, 0.5, 0.1])
    lo, hi = np.array([-0.8, -np.inf]), np.array([0.8, np.inf])
    Xn, Un = forward_pass(dyn, X, U, k, K, alphas, lo, hi)
    assert Xn.shape == (3, T + 1, NX) and Un.shape == (3, T, NU)
    clipped = 0
    for i, a in enumerate(alphas):
        xs, us = _by_hand(dyn, X, U, k, K, a, lo, hi)
        np.testing.assert_allclose(Xn[i], xs, rtol=0.0, atol=1e-12)
        np.testing.assert_allclose(Un[i], us, rtol=0.0, atol=1e-12)
        clipped += int(np.sum(np.abs(us[:, 0]) == 0.8))
    assert clipped > 0  # the bound is exercised
    assert dyn.calls == [(3, NX)] * T  # one batched step per time step


def test_a_single_step_size_steps_a_single_point() -> None:
    """One alive rollout is passed to ``step`` as one point of shape (n_x,) (seed 3, 1e-12)."""
    dyn, X, U, k, K = _problem()
    lo, hi = np.full(NU, -np.inf), np.full(NU, np.inf)
    Xn, Un = forward_pass(dyn, X, U, k, K, np.array([0.3]), lo, hi)
    xs, us = _by_hand(dyn, X, U, k, K, 0.3, lo, hi)
    np.testing.assert_allclose(Xn[0], xs, rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(Un[0], us, rtol=0.0, atol=1e-12)
    assert dyn.calls == [(NX,)] * T


def _integrator(limit: float = np.inf) -> Linear:
    """``x_{t+1} = x + u`` in one dimension: states are exact small integers."""
    return Linear(np.eye(1), np.eye(1), limit)


def _ramp(alphas: list[float], dyn: Linear, max_state: float = 1e8,
          T_: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """``u_t = alpha`` (k = 1, K = 0, nominal zero): state ``t alpha`` exactly."""
    Z = np.zeros((T_ + 1, 1))
    return forward_pass(dyn, Z, np.zeros((T_, 1)), np.ones((T_, 1)), np.zeros((T_, 1, 1)),
                        np.array(alphas), np.array([-np.inf]), np.array([np.inf]),
                        max_state=max_state)


def test_a_state_beyond_max_state_stops_its_rollout_only() -> None:
    """``|x| > max_state`` cuts from that state on; a state equal to it is kept (exact)."""
    dyn = _integrator()
    Xn, Un = _ramp([1.0, 2.0, 0.5], dyn, max_state=2.0)
    nan = np.nan
    np.testing.assert_array_equal(Xn[:, :, 0], [[0, 1, 2, nan, nan], [0, 2, nan, nan, nan],
                                                [0, 0.5, 1, 1.5, 2]])
    # the control that produced the bad state is kept, the later ones are NaN
    np.testing.assert_array_equal(Un[:, :, 0], [[1, 1, 1, nan], [2, 2, nan, nan],
                                                [0.5, 0.5, 0.5, 0.5]])
    # after the cut only the rollouts still alive are stepped
    assert dyn.calls == [(3, 1), (3, 1), (2, 1), (1,)]


def test_non_finite_states_stop_their_rollout() -> None:
    """A NaN or infinite next state is cut like a too large one (exact)."""
    dyn = _integrator()
    Xn, Un = _ramp([1.0, np.inf], dyn, T_=2)
    # inf inputs: the rollout with alpha = inf reaches inf at state 1
    np.testing.assert_array_equal(Xn[:, :, 0], [[0, 1, 2], [0, np.nan, np.nan]])
    np.testing.assert_array_equal(Un[1, :, 0], [np.inf, np.nan])


def test_all_rollouts_cut_ends_the_loop() -> None:
    """Once no rollout is alive ``step`` is not called again (exact)."""
    dyn = _integrator()
    Xn, _ = _ramp([3.0, 5.0], dyn, max_state=2.0)
    assert np.isnan(Xn[:, 1:]).all() and (Xn[:, 0] == 0).all()
    assert dyn.calls == [(2, 1)]


def test_divergence_error_is_sorted_out_per_rollout() -> None:
    """A batch that raises is re-stepped one rollout at a time; the raising ones are cut."""
    dyn = _integrator(limit=2.0)
    Xn, Un = _ramp([1.0, 2.0, 0.5], dyn)  # max_state 1e8: only the dynamics stops them
    nan = np.nan
    np.testing.assert_array_equal(Xn[:, :, 0], [[0, 1, 2, nan, nan], [0, 2, nan, nan, nan],
                                                [0, 0.5, 1, 1.5, 2]])
    np.testing.assert_array_equal(Un[0, :, 0], [1, 1, 1, nan])
    # t = 1: the batch raises (state 4), then the three one by one; t = 2: batch of two raises,
    # then both alone; t = 3: the last one alone
    assert dyn.calls == [(3, 1), (3, 1), (1,), (1,), (1,), (2, 1), (1,), (1,), (1,)]


def test_divergence_of_the_last_rollout_cuts_it() -> None:
    """A single alive rollout that raises is cut without a second call (exact)."""
    dyn = _integrator(limit=2.0)
    Xn, _ = _ramp([1.5], dyn)
    np.testing.assert_array_equal(Xn[0, :, 0], [0, 1.5, np.nan, np.nan, np.nan])
    assert dyn.calls == [(1,), (1,)]


def test_open_loop_rollout_equals_the_loop_by_hand() -> None:
    """``x_{t+1} = A x_t + B u_t`` from ``x0`` (seed 3, 1e-12); ``T = 0`` gives ``x0`` alone."""
    dyn, X, U, _, _ = _problem()
    got = rollout_open_loop(dyn, X[0], U)
    want = [X[0]]
    for t in range(T):
        want.append(dyn.A @ want[t] + dyn.B @ U[t])
    np.testing.assert_allclose(got, np.array(want), rtol=0.0, atol=1e-12)
    assert dyn.calls == [(NX,)] * T
    np.testing.assert_array_equal(rollout_open_loop(dyn, X[0], U[:0]), X[:1])


def test_open_loop_rollout_lets_the_dynamics_raise() -> None:
    with pytest.raises(DivergenceError, match=r"^state beyond 2\.0$"):
        rollout_open_loop(_integrator(limit=2.0), np.zeros(1), np.ones((3, 1)))
