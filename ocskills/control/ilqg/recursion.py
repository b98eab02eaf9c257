r"""The iLQG backward recursion on validated arrays (the hot path), compiled or as reference.

The equations are those of :mod:`ocskills.control.ilqg.backward` (Tassa, Erez & Todorov 2012,
eqs. (5), (10), (11); the box QP of Tassa, Mansard & Todorov 2014, :mod:`box_qp`); on
``z = [x, u]`` with ``F_t = [A_t, B_t]`` each step computes

.. math::

    Q_{zz} = l_{zz} + F^T (V_{xx}' F), \qquad Q_z = l_z + F^T V_x', \qquad
    [k, K] = -\tilde Q_{uu}^{-1} [Q_u, \tilde Q_{ux}],

    V_x = Q_x + K^T (Q_{uu} k + Q_u) + Q_{ux}^T k, \qquad
    V_{xx} = \operatorname{sym}\big(Q_{xx} + K^T (Q_{uu} K + Q_{ux}) + Q_{ux}^T K\big).

:func:`backward_recursion` runs them as the numba kernel of
:mod:`~ocskills.control.ilqg.recursion_kernel` (``compiled=True``, the default) or as the
numpy / LAPACK loop of :mod:`~ocskills.control.ilqg.recursion_reference`; both return a
:class:`BackwardPass` with the expected change ``dV`` summed by :func:`expected_change`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ocskills.control.costs.trajectory_cost import QuadraticModel
from ocskills.core.types import BoolArray, FloatArray


class BackwardPass(NamedTuple):
    """Output of :func:`~ocskills.control.ilqg.backward.backward_pass`.

    Attributes
    ----------
    k : ndarray, shape (T, n_u)
        Feed-forward steps ``du_t`` (the optimal open-loop change of ``u_t``).
    K : ndarray, shape (T, n_u, n_x)
        Feedback gains on ``dx_t`` (zero rows for clamped controls).
    dV : ndarray, shape (2,)
        ``(sum_t k^T Q_u, sum_t 1/2 k^T Q_uu k)``: expected change
        ``alpha dV[0] + alpha^2 dV[1]`` of the cost for the step ``alpha k``.
    Vx : ndarray, shape (T + 1, n_x)
    Vxx : ndarray, shape (T + 1, n_x, n_x)
        Value-function derivatives.
    free : ndarray of bool, shape (T, n_u)
        Controls not clamped at a limit.
    noise_weights : ndarray, shape (T, n_u)
        ``w_t`` of the multiplicative noise (zeros without it): the noise adds
        ``1/2 sum_t w_t . u_t^2`` to the expected cost.
    noise_constant : float
        Expected cost of the additive noise, ``1/2 sum_t tr(W_t V_xx')``.
    failed_step : int or None
        Step at which ``Q_uu`` (regularized) was not positive definite; ``None`` on success.
    """

    k: FloatArray
    K: FloatArray
    dV: FloatArray
    Vx: FloatArray
    Vxx: FloatArray
    free: BoolArray
    noise_weights: FloatArray
    noise_constant: float
    failed_step: int | None


def stacked_blocks(
    A: FloatArray, B: FloatArray, model: QuadraticModel
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``F = [A, B]`` (T, n_x, n_z), ``l_zz`` (T, n_z, n_z) and ``l_z`` (T, n_z), ``z = [x, u]``."""
    T, n_x, n_u = B.shape
    F = np.concatenate([A, B], axis=2)
    lzz = np.empty((T, n_x + n_u, n_x + n_u))
    lzz[:, :n_x, :n_x] = model.lxx[:T]
    lzz[:, n_x:, n_x:] = model.luu
    lzz[:, n_x:, :n_x] = model.lux
    lzz[:, :n_x, n_x:] = np.swapaxes(model.lux, 1, 2)
    lz = np.concatenate([model.lx[:T], model.lu], axis=1)
    return F, lzz, lz


def expected_change(k: FloatArray, Qu: FloatArray, Quu_k: FloatArray,
                    failed: int | None) -> FloatArray:
    """``dV = (sum_t k^T Q_u, sum_t 1/2 k^T Q_uu k)`` over the steps done, from ``t = T-1`` down.

    ``k``, ``Qu`` and ``Quu_k`` (T, n_u); a failed pass sums the steps after ``failed`` only.
    """
    done = 0 if failed is None else failed + 1
    ks = k[done:, None, :]
    d0 = np.matmul(ks, Qu[done:, :, None])[::-1, 0, 0]
    d1 = np.matmul(0.5 * ks, Quu_k[done:, :, None])[::-1, 0, 0]
    return np.array([np.cumsum(d0)[-1] if d0.size else 0.0,
                     np.cumsum(d1)[-1] if d1.size else 0.0])


def backward_recursion(
    A: FloatArray,
    B: FloatArray,
    model: QuadraticModel,
    U: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    mu: float,
    reg_type: str,
    k_warm: FloatArray | None,
    sig_m2: FloatArray | None = None,
    sig_a2: FloatArray | None = None,
    state_cov: FloatArray | None = None,
    compiled: bool = True,
) -> BackwardPass:
    r"""The backward pass on validated float64 arrays (no input checks: the hot path).

    Parameters
    ----------
    A : ndarray, shape (T, n_x, n_x)
    B : ndarray, shape (T, n_x, n_u)
        Dynamics Jacobians.
    model : QuadraticModel
        Cost derivatives of the shapes documented there (float64).
    U : ndarray, shape (T, n_u)
        Nominal controls, inside ``[lo, hi]``.
    lo, hi : ndarray, shape (n_u,)
        Control limits (``-inf`` / ``inf`` for none).
    mu : float
        Regularization ``>= 0``.
    reg_type : {"control", "state"}
        Add ``mu I`` to ``Q_uu``, or use ``V_xx' + mu I`` inside ``Q_uu`` and ``Q_ux``
        (Tassa 2012 eq. (10)).
    k_warm : ndarray, shape (T, n_u), optional
        Warm start of the box QPs (default 0; projected onto the box).
    sig_m2, sig_a2 : ndarray, shape (n_u,), optional
        Variances of the multiplicative and additive control noise (see
        :mod:`ocskills.control.ilqg.backward`).
    state_cov : ndarray, shape (n_x, n_x), optional
        Covariance ``W`` of the additive state noise.
    compiled : bool
        Run the numba kernel of :mod:`~ocskills.control.ilqg.recursion_kernel` (default), or
        the numpy / LAPACK reference loop of this module; they agree to round-off.

    Returns
    -------
    BackwardPass
        On failure (``failed_step`` set) the arrays hold the steps done so far.
    """
    if compiled:
        return _compiled_recursion(A, B, model, U, lo, hi, mu, reg_type, k_warm, sig_m2,
                                   sig_a2, state_cov)
    from ocskills.control.ilqg.recursion_reference import reference_recursion

    return reference_recursion(A, B, model, U, lo, hi, mu, reg_type, k_warm, sig_m2, sig_a2,
                               state_cov)


def _compiled_recursion(
    A: FloatArray, B: FloatArray, model: QuadraticModel, U: FloatArray, lo: FloatArray,
    hi: FloatArray, mu: float, reg_type: str, k_warm: FloatArray | None,
    sig_m2: FloatArray | None, sig_a2: FloatArray | None, state_cov: FloatArray | None,
) -> BackwardPass:
    """:func:`backward_recursion` through the numba kernel (imported on first use)."""
    from ocskills.control.ilqg.recursion_kernel import backward_kernel

    T, n_x, n_u = B.shape
    F, lzz, lz = stacked_blocks(A, B, model)
    Vx = np.zeros((T + 1, n_x))
    Vxx = np.zeros((T + 1, n_x, n_x))
    Vx[T] = model.lx[T]
    Vxx[T] = 0.5 * (model.lxx[T] + model.lxx[T].T)
    k, K = np.zeros((T, n_u)), np.zeros((T, n_u, n_x))
    free = np.ones((T, n_u), dtype=bool)
    wts, Qu, Quu_k = np.zeros((T, n_u)), np.zeros((T, n_u)), np.zeros((T, n_u))
    none_u = np.zeros(n_u)
    failed, const = backward_kernel(
        F, lzz, lz, np.ascontiguousarray(U), lo, hi, float(mu), reg_type == "state",
        np.zeros((T, n_u)) if k_warm is None else np.ascontiguousarray(k_warm),
        none_u if sig_m2 is None else sig_m2, none_u if sig_a2 is None else sig_a2,
        np.zeros((n_x, n_x)) if state_cov is None else np.ascontiguousarray(state_cov),
        sig_m2 is not None, sig_a2 is not None, state_cov is not None,
        k, K, Vx, Vxx, free, wts, Qu, Quu_k)
    fail = None if failed < 0 else int(failed)
    return BackwardPass(k, K, expected_change(k, Qu, Quu_k, fail), Vx, Vxx, free, wts,
                        float(const), fail)
