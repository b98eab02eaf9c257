r"""One AICO sweep at a fixed linearization (steps 2-4 of Algorithm 2, ch. 8 appendix).

:func:`local_model` computes the task messages ``phi_t = N[x | r_t, R_t]`` (eq. (8.13)) with
the joint-limit terms and the control priors ``N[u | h_t, H_hat_t]`` with the torque-limit
terms (eq. (8.17)), both with active sets taken at the current trajectory;
:func:`message_sweep` runs the backward messages with the controller (eqs. (8.22)-(8.26)) and,
optionally, the forward messages and beliefs (eqs. (8.19)-(8.21), (8.8)) in the Riccati form of
:mod:`ocskills.control.aico.riccati_messages`. The validation of AICO's limit and noise arguments
(:func:`limit_terms`, :func:`process_noise_covariance`) lives here with the terms they build.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ocskills.control.aico import gaussian_messages as gm
from ocskills.control.aico import riccati_messages as rm
from ocskills.control.costs.trajectory_cost import TrajectoryCost
from ocskills.core.exceptions import ConfigError
from ocskills.core.shapes import check_array, check_bounds
from ocskills.core.types import FloatArray


class Sweep(NamedTuple):
    """One AICO message-passing sweep at a fixed linearization (steps 2-4 of Algorithm 2).

    Attributes
    ----------
    o : ndarray, shape (T, n_u)
    O : ndarray, shape (T, n_u, n_x)
        Controller of eqs. (8.25), (8.26).
    M : ndarray, shape (T, n_u, n_u)
        Precision of ``P(u_t | x_t)``.
    s, S : ndarray, shape (T + 1, n_x), (T + 1, n_x, n_x) or None
        Forward messages (None when beliefs are not computed).
    v, V : ndarray, shape (T + 1, n_x), (T + 1, n_x, n_x)
        Backward messages (``v_T = 0``, ``V_T = 0``).
    r, R : ndarray, shape (T + 1, n_x), (T + 1, n_x, n_x)
        Task messages including the joint-limit terms.
    h, H_hat : ndarray, shape (T, n_u), (T, n_u, n_u)
        Control priors including the torque-limit terms.
    belief_mean, belief_cov : ndarray or None
        ``b_t`` of eq. (8.8) in moment form. With ``S_0 = 1e10 I`` the forward messages have
        condition numbers near 1e10, so beliefs are accurate to about 1e-6 relative.
    """

    o: FloatArray
    O: FloatArray  # noqa: E741 - the thesis' symbol
    M: FloatArray
    s: FloatArray | None
    S: FloatArray | None
    v: FloatArray
    V: FloatArray
    r: FloatArray
    R: FloatArray
    h: FloatArray
    H_hat: FloatArray
    belief_mean: FloatArray | None
    belief_cov: FloatArray | None


def message_sweep(
    A: FloatArray,
    a: FloatArray,
    B: FloatArray,
    R: FloatArray,
    r: FloatArray,
    H_hat: FloatArray,
    h: FloatArray,
    Q: FloatArray,
    x0: FloatArray,
    prior_precision: float = 1e10,
    compute_beliefs: bool = True,
    compiled: bool = True,
) -> Sweep:
    r"""Forward messages, backward messages and controller of one linearization.

    Parameters
    ----------
    A : ndarray, shape (T, n_x, n_x)
    a : ndarray, shape (T, n_x)
    B : ndarray, shape (T, n_x, n_u)
        Linearized dynamics ``x_{t+1} = A_t x_t + a_t + B_t u_t`` (eq. (8.12)).
    R, r : ndarray, shape (T + 1, n_x, n_x), (T + 1, n_x)
        Task messages (eq. (8.13)).
    H_hat, h : ndarray, shape (T, n_u, n_u), (T, n_u)
        Control priors (eq. (8.17)); ``H_hat_t`` positive definite.
    Q : ndarray, shape (T, n_x, n_x)
        Process noise.
    x0 : ndarray, shape (n_x,)
        Initial state; ``alpha_0 = N[x | S_0 x_0, S_0]`` with ``S_0 = prior_precision I``.
    prior_precision : float
        ``S_0`` of Algorithm 2 (1e10).
    compute_beliefs : bool
        Compute forward messages and beliefs (they need invertible ``A_t``; the controller
        does not use them).
    compiled : bool
        Run the message passes as the numba kernels of
        :mod:`~ocskills.control.aico.riccati_kernel` (default) or as the numpy reference loops;
        they agree to round-off.

    Returns
    -------
    Sweep
    """
    T, n_x = a.shape
    v, V, ctrl = rm.backward_pass(r, R, A, a, B, H_hat, h, Q, compiled)
    s = S = mean = cov = None
    if compute_beliefs:
        A_inv = gm.invert_transition(A)
        S0 = prior_precision * np.eye(n_x)
        s, S = rm.forward_pass(S0 @ x0, S0, r, R, A_inv, a, B, H_hat, h, Q, compiled)
        mean, cov = gm.belief(s, S, v, V, r, R)
    return Sweep(ctrl.o, ctrl.O, ctrl.M, s, S, v, V, r, R, h, H_hat, mean, cov)


def process_noise_covariance(value: ArrayLike, T: int, n_x: int) -> FloatArray:
    """``Q_t`` (T, n_x, n_x) from a scalar ``q`` (``q I``), a diagonal (n_x,) or a matrix.

    Raises
    ------
    ShapeError, NonFiniteError
        Bad shape or entries.
    ConfigError
        If ``Q_t`` is not symmetric positive semi-definite.
    """
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 0:
        arr = float(arr) * np.eye(n_x)
    elif arr.ndim == 1:
        arr = np.diag(check_array("process_noise", arr, (n_x,)))
    if arr.ndim == 2:
        arr = np.broadcast_to(check_array("process_noise", arr, (n_x, n_x)), (T, n_x, n_x))
    arr = check_array("process_noise", arr, (T, n_x, n_x))
    if not np.allclose(arr, np.swapaxes(arr, 1, 2), rtol=1e-10, atol=1e-14):
        raise ConfigError("process_noise must be symmetric")
    if np.min(np.linalg.eigvalsh(arr)) < -1e-12 * max(1.0, float(np.abs(arr).max())):
        raise ConfigError("process_noise must be positive semi-definite (a covariance)")
    return np.array(arr)


def _bounds(
    name: str, low: ArrayLike | None, high: ArrayLike | None, n: int
) -> tuple[FloatArray, FloatArray]:
    lo = np.full(n, -np.inf) if low is None else np.asarray(low, dtype=np.float64)
    hi = np.full(n, np.inf) if high is None else np.asarray(high, dtype=np.float64)
    lo, hi = np.broadcast_to(lo, (n,)).copy(), np.broadcast_to(hi, (n,)).copy()
    return check_bounds(name, lo, hi)


def _weight(name: str, value: ArrayLike, n: int) -> FloatArray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim > 1 or arr.size not in (1, n):
        raise ConfigError(f"{name} must be a scalar or have {n} entries, got shape {arr.shape}")
    w = np.broadcast_to(arr, (n,)).copy()
    if not np.all(np.isfinite(w)) or np.any(w <= 0):
        raise ConfigError(f"{name} must be positive and finite, got {value!r}")
    return w


class Limits(NamedTuple):
    """Torque and joint limits with their penalty weights (eq. (8.17), ch. 8 appendix).

    Attributes
    ----------
    u_low, u_high, u_weight : ndarray, shape (n_u,)
        Torque limits (``-inf``/``inf`` for none) and ``diag(H^U) = diag(H^L)`` where active.
    x_low, x_high, x_weight : ndarray, shape (n_x,)
        Joint (state) limits and ``diag(R^U) = diag(R^L)`` where active.
    """

    u_low: FloatArray
    u_high: FloatArray
    u_weight: FloatArray
    x_low: FloatArray
    x_high: FloatArray
    x_weight: FloatArray

    def penalty(self, X: FloatArray, U: FloatArray) -> float:
        """Sum of the active limit penalties along ``X`` (T + 1, n_x), ``U`` (T, n_u)."""
        return float(np.sum(gm.limit_penalty(U, self.u_low, self.u_high, self.u_weight))
                     + np.sum(gm.limit_penalty(X, self.x_low, self.x_high, self.x_weight)))


def limit_terms(
    u_low: ArrayLike | None, u_high: ArrayLike | None, torque_limit_weight: ArrayLike,
    x_low: ArrayLike | None,
    x_high: ArrayLike | None,
    state_limit_weight: ArrayLike,
    n_u: int,
    n_x: int,
) -> Limits:
    """Validated :class:`Limits` (``None`` bounds mean unlimited; scalars broadcast).

    Raises
    ------
    BoundsError
        A lower bound above its upper bound.
    ConfigError
        A weight that is not positive and finite, or not a scalar or ``n_u`` / ``n_x`` entries.
    """
    ul, uh = _bounds("torque limits", u_low, u_high, n_u)
    xl, xh = _bounds("state limits", x_low, x_high, n_x)
    return Limits(ul, uh, _weight("torque_limit_weight", torque_limit_weight, n_u),
                  xl, xh, _weight("state_limit_weight", state_limit_weight, n_x))


def local_model(
    cost: TrajectoryCost, X: FloatArray, U: FloatArray, limits: Limits
) -> tuple[FloatArray, FloatArray, gm.ControlPrior]:
    """Task messages and control priors at ``(X, U)`` (eqs. (8.13), (8.17), Algorithm 2).

    Parameters
    ----------
    cost : TrajectoryCost
        Intrinsic cost, quadratized at ``(X, U)``.
    X, U : ndarray, shape (T + 1, n_x), (T, n_u)
        Current trajectory; it also decides the active limit sets.
    limits : Limits
        Torque and joint limits with their weights.

    Returns
    -------
    R, r : ndarray, shape (T + 1, n_x, n_x), (T + 1, n_x)
    prior : ControlPrior
        Batched over ``t = 0 .. T-1``.

    Raises
    ------
    ConfigError
        If the cost couples states and controls (``l_ux != 0``): AICO factorises
        ``P(z_t | x_t, u_t) = P(z_t | x_t) P(u_t)``; or if some ``H_hat_t`` is not
        positive definite.
    """
    qm = cost.quadratize(X, U)
    lux = np.asarray(qm.lux, dtype=np.float64)
    scale = max(1.0, float(np.abs(qm.lxx).max()), float(np.abs(qm.luu).max()))
    if lux.size and float(np.abs(lux).max()) > 1e-10 * scale:
        raise ConfigError(
            "AICO needs a cost without state-control cross terms (l_ux = 0), since it factorises "
            "P(z_t | x_t, u_t) = P(z_t | x_t) P(u_t) (eqs. (8.13), (8.14)); use iLQG instead"
        )
    R, r = gm.task_message(np.asarray(qm.lxx), np.asarray(qm.lx), X)
    H, hc = gm.task_message(np.asarray(qm.luu), np.asarray(qm.lu), U)
    R, r = gm.state_limit_message(R, r, X, limits.x_low, limits.x_high, limits.x_weight)
    prior = gm.control_prior(H, hc, U, limits.u_low, limits.u_high, limits.u_weight)
    eig = np.linalg.eigvalsh(prior.H_hat)
    if np.any(eig.min(axis=-1) <= 0):
        t = int(np.flatnonzero(eig.min(axis=-1) <= 0)[0])
        raise ConfigError(
            f"AICO needs a positive definite control cost (H_t = l_uu / 2 > 0, eq. (8.14)); "
            f"step {t} has smallest eigenvalue {eig[t].min():.3g}"
        )
    return R, r, prior
