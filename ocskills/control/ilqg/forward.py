r"""The iLQG forward pass: closed-loop rollouts of the updated law on the model, as pure functions.

For a step size ``alpha`` the new trajectory follows the nominal one with feedback
(Tassa, Mansard & Todorov 2014, eq. (4) with the clamping of their Algorithm 2):

.. math:: \hat x_0 = \bar x_0, \qquad
          \hat u_t = \operatorname{clip}\big(\bar u_t + \alpha k_t
          + K_t (\hat x_t - \bar x_t), lo, hi\big), \qquad
          \hat x_{t+1} = f(\hat x_t, \hat u_t).

Several step sizes are rolled out together, one batched ``dynamics.step`` per time step, or,
for dynamics with a CasADi step function, as one compiled rollout over the whole horizon
(:mod:`ocskills.control.dynamics.compiled_dynamics`; same results to rounding).
"""

from __future__ import annotations

import numpy as np

from ocskills.control.dynamics.compiled_dynamics import compiled_dynamics
from ocskills.core.exceptions import DivergenceError
from ocskills.core.protocols import Dynamics
from ocskills.core.types import FloatArray


def rollout_open_loop(dynamics: Dynamics, x0: FloatArray, U: FloatArray) -> FloatArray:
    """States (T + 1, n_x) of ``x_{t+1} = f(x_t, u_t)`` from ``x0``.

    With a compiled step (see :mod:`ocskills.control.dynamics.compiled_dynamics`) the rollout is one
    call; if it leaves the finite numbers it is repeated step by step so that ``dynamics.step``
    decides (e.g. raises :class:`DivergenceError`).
    """
    fast = compiled_dynamics(dynamics)
    if fast is not None and U.shape[0] > 0 and np.all(np.isfinite(x0)) \
            and np.all(np.isfinite(U)):
        X = fast.rollout_open_loop(x0, U)
        if np.all(np.isfinite(X)):
            return X
    return _rollout_open_loop_steps(dynamics, x0, U)


def _rollout_open_loop_steps(dynamics: Dynamics, x0: FloatArray, U: FloatArray) -> FloatArray:
    X = np.empty((U.shape[0] + 1, x0.shape[0]))
    X[0] = x0
    for t in range(U.shape[0]):
        X[t + 1] = dynamics.step(X[t], U[t])
    return X


def forward_pass(
    dynamics: Dynamics,
    X: FloatArray,
    U: FloatArray,
    k: FloatArray,
    K: FloatArray,
    alphas: FloatArray,
    u_low: FloatArray,
    u_high: FloatArray,
    max_state: float = 1e8,
    c_code: bool = True,
) -> tuple[FloatArray, FloatArray]:
    r"""Closed-loop rollouts for several step sizes at once.

    ``\hat u_t = clip(\bar u_t + alpha k_t + K_t (\hat x_t - \bar x_t))``, starting at
    ``X[0]``; one batched ``dynamics.step`` per time step over the step sizes still alive.
    A rollout whose state becomes non-finite, exceeds ``max_state`` in magnitude, or makes
    the dynamics raise :class:`DivergenceError` is stopped and filled with NaN.

    With a compiled step (see :mod:`ocskills.control.dynamics.compiled_dynamics`) and finite inputs,
    all rollouts run in one call over the horizon and are cut afterwards at their first
    non-finite or too large state (for such dynamics ``step`` raises exactly there);
    ``c_code`` allows its C-compiled step (the same results).

    Returns
    -------
    Xn : ndarray, shape (n_alpha, T + 1, n_x)
    Un : ndarray, shape (n_alpha, T, n_u)
    """
    fast = compiled_dynamics(dynamics)
    if fast is not None and U.shape[0] > 0 and all(
            np.all(np.isfinite(v)) for v in (X, U, k, K, alphas)):
        Xn, Un = fast.rollout_feedback(X, U, k, K, alphas, u_low, u_high, c_code=c_code)
        with np.errstate(invalid="ignore"):
            bad = ~np.isfinite(Xn[:, 1:]).all(axis=2) | (np.abs(Xn[:, 1:]).max(axis=2)
                                                         > max_state)
        for i in np.flatnonzero(bad.any(axis=1)):
            t = int(np.argmax(bad[i]))  # state t + 1 is the first bad one
            Xn[i, t + 1:] = np.nan
            Un[i, t + 1:] = np.nan
        return Xn, Un
    return _forward_pass_steps(dynamics, X, U, k, K, alphas, u_low, u_high, max_state)


def _forward_pass_steps(
    dynamics: Dynamics,
    X: FloatArray,
    U: FloatArray,
    k: FloatArray,
    K: FloatArray,
    alphas: FloatArray,
    u_low: FloatArray,
    u_high: FloatArray,
    max_state: float,
) -> tuple[FloatArray, FloatArray]:
    """Step-by-step version of :func:`forward_pass` through the Dynamics protocol."""
    na, (T, n_u), n_x = alphas.shape[0], U.shape, X.shape[1]
    Xn = np.full((na, T + 1, n_x), np.nan)
    Un = np.full((na, T, n_u), np.nan)
    Xn[:, 0] = X[0]
    alive = np.arange(na)
    for t in range(T):
        u = U[t] + alphas[alive, None] * k[t] + (Xn[alive, t] - X[t]) @ K[t].T
        Un[alive, t] = np.clip(u, u_low, u_high)
        try:
            if alive.size == 1:
                nxt = np.asarray(dynamics.step(Xn[alive[0], t], Un[alive[0], t]))[None]
            else:
                nxt = np.asarray(dynamics.step(Xn[alive, t], Un[alive, t]))
        except DivergenceError:
            nxt = np.full((alive.size, n_x), np.nan)
            if alive.size > 1:  # find the rollouts that diverged
                for j, i in enumerate(alive):
                    try:
                        nxt[j] = dynamics.step(Xn[i, t], Un[i, t])
                    except DivergenceError:
                        pass
        ok = np.all(np.isfinite(nxt), axis=1)
        ok[ok] = np.max(np.abs(nxt[ok]), axis=1) <= max_state
        Xn[alive[ok], t + 1] = nxt[ok]
        alive = alive[ok]
        if alive.size == 0:
            break
    return Xn, Un
