"""AICO's rollout of the new mode: ``u_t = o_hat_t + O_hat_t x_t`` from ``x_0`` (Algorithm 2).

Step 5 of an AICO iteration (:mod:`ocskills.control.aico.driver`): the blended controller is
simulated
on the linearized model (the thesis) or on ``dynamics.step``; states that become non-finite or
exceed :data:`BLOWUP` raise :class:`~ocskills.core.exceptions.DivergenceError` naming the step.
"""

from __future__ import annotations

import numpy as np

from ocskills.control.dense_kernels import affine_rollout
from ocskills.control.dynamics.compiled_dynamics import compiled_dynamics
from ocskills.core.exceptions import DivergenceError
from ocskills.core.protocols import Dynamics
from ocskills.core.types import FloatArray

#: States beyond this magnitude count as a diverged iteration.
BLOWUP = 1e10


def simulate_mode(
    dynamics: Dynamics,
    x0: FloatArray,
    o: FloatArray,
    O: FloatArray,  # noqa: E741
    A: FloatArray,
    a: FloatArray,
    B: FloatArray,
    linear: bool,
    blowup: float = BLOWUP,
    c_code: bool = True,
) -> tuple[FloatArray, FloatArray]:
    """Roll out ``u_t = o_t + O_t x_t`` on the linearized model or on ``dynamics``.

    Parameters
    ----------
    dynamics : Dynamics
        Used when ``linear`` is false.
    x0 : ndarray, shape (n_x,)
    o, O : ndarray, shape (T, n_u), (T, n_u, n_x)
        Controller.
    A, a, B : ndarray, shape (T, n_x, n_x), (T, n_x), (T, n_x, n_u)
        Linearized dynamics ``x_{t+1} = A_t x_t + a_t + B_t u_t`` (eq. (8.12)).
    linear : bool
        Simulate the linearized model (else ``dynamics``).
    blowup : float
        States beyond this magnitude count as diverged (default :data:`BLOWUP`).
    c_code : bool
        Compiled code: the numba loop of :func:`~ocskills.control.dense_kernels.
        affine_rollout` for the linearized model (equal to the numpy loop to round-off), the
        C-compiled rollout step of a CasADi dynamics (the same results).

    Returns
    -------
    X : ndarray, shape (T + 1, n_x)
    U : ndarray, shape (T, n_u)

    Raises
    ------
    DivergenceError
        A simulated state is non-finite or exceeds ``blowup``.

    Notes
    -----
    The linear case runs the closed loop ``x_{t+1} = (A_t + B_t O_t) x_t + (a_t + B_t o_t)``
    with the closed-loop terms built in one batched product; the nonlinear case uses the
    compiled rollout when ``dynamics`` has a CasADi step function
    (:mod:`ocskills.control.dynamics.compiled_dynamics`). Divergence is checked once, after the
    loop,
    and reported at the first bad step; a failed compiled rollout is repeated step by step
    so that ``dynamics.step`` decides what to raise.
    """
    T = o.shape[0]
    if linear:
        A_cl = A + B @ O
        a_cl = a + (B @ o[:, :, None])[:, :, 0]
        X = np.empty((T + 1, x0.shape[0]))
        X[0] = x0
        with np.errstate(all="ignore"):
            if c_code:
                affine_rollout(np.ascontiguousarray(A_cl), np.ascontiguousarray(a_cl), X)
            else:
                for t in range(T):
                    X[t + 1] = A_cl[t] @ X[t] + a_cl[t]
            U = o + (O @ X[:-1, :, None])[:, :, 0]
        check_blowup(X, blowup)
        return X, U
    fast = compiled_dynamics(dynamics) if T > 0 else None
    if fast is not None and np.all(np.isfinite(o)) and np.all(np.isfinite(O)):
        # u = o + 0 k + O (x - 0): the law of the forward pass with a zero nominal state
        n_u = o.shape[1]
        Xn, Un = fast.rollout_feedback(np.zeros((T + 1, x0.shape[0])), o, np.zeros_like(o), O,
                                       np.zeros(1), np.full(n_u, -np.inf), np.full(n_u, np.inf),
                                       x0=x0, c_code=c_code)
        if np.all(np.isfinite(Xn)) and np.abs(Xn).max() <= blowup:
            return Xn[0], Un[0]
    return simulate_steps(dynamics, x0, o, O, blowup)


def blowup_error(t: int, blowup: float = BLOWUP) -> DivergenceError:
    """The :class:`DivergenceError` of a simulated state diverging at step ``t``."""
    return DivergenceError(
        f"AICO iteration diverged: the simulated state at step {t} is non-finite or "
        f"exceeds {blowup:.0e}; try a learning rate eta < 1, a better initial trajectory "
        "or larger control costs"
    )


def check_blowup(X: FloatArray, blowup: float = BLOWUP) -> None:
    """Raise :func:`blowup_error` at the first diverged state of ``X[1:]`` (T + 1, n_x)."""
    with np.errstate(invalid="ignore"):
        bad = ~np.isfinite(X[1:]).all(axis=1) | (np.abs(X[1:]).max(axis=1) > blowup)
    if np.any(bad):
        raise blowup_error(int(np.argmax(bad)) + 1, blowup)


def simulate_steps(
    dynamics: Dynamics, x0: FloatArray, o: FloatArray, O: FloatArray,  # noqa: E741
    blowup: float = BLOWUP,
) -> tuple[FloatArray, FloatArray]:
    """Roll out ``u_t = o_t + O_t x_t`` with ``dynamics.step``, checking every state."""
    T = o.shape[0]
    X = np.zeros((T + 1, x0.shape[0]))
    U = np.zeros_like(o)
    X[0] = x0
    for t in range(T):
        U[t] = o[t] + O[t] @ X[t]
        X[t + 1] = dynamics.step(X[t], U[t])
        if not np.all(np.isfinite(X[t + 1])) or np.abs(X[t + 1]).max() > blowup:
            raise blowup_error(t + 1, blowup)
    return X, U

