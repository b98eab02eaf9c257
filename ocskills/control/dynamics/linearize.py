r"""Batched linearization of any discrete dynamics along a trajectory.

Around a nominal trajectory ``(x_t, u_t)`` the dynamics ``x_{t+1} = f(x_t, u_t)`` are replaced
by their first-order Taylor expansion, written as an affine system in absolute coordinates

.. math:: x_{t+1} \approx A_t x + B_t u + c_t, \qquad
          A_t = \partial f / \partial x, \; B_t = \partial f / \partial u, \;
          c_t = f(x_t, u_t) - A_t x_t - B_t u_t .

All ``T`` Jacobians come from one batched :meth:`~ocskills.core.protocols.Dynamics.jacobians`
call and all ``T`` steps from one batched ``step`` call, so no per-step Python work is done;
dynamics with a CasADi step function get steps and Jacobians from one compiled call
(:mod:`ocskills.control.dynamics.compiled_dynamics`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ocskills.control.dynamics.compiled_dynamics import compiled_dynamics
from ocskills.core.exceptions import DivergenceError, ShapeError
from ocskills.core.protocols import Dynamics
from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray


class Linearization(NamedTuple):
    """Affine model ``x_{t+1} ~ A_t x_t + B_t u_t + c_t`` along a trajectory.

    Attributes
    ----------
    A : ndarray, shape (T, n_x, n_x)
    B : ndarray, shape (T, n_x, n_u)
    c : ndarray, shape (T, n_x)
    """

    A: FloatArray
    B: FloatArray
    c: FloatArray


def linearize_trajectory(dynamics: Dynamics, X: ArrayLike, U: ArrayLike,
                         c_code: bool = True) -> Linearization:
    """Linearize ``dynamics`` at every step of ``(X, U)``.

    Parameters
    ----------
    dynamics : Dynamics
        Any discrete dynamics with batched ``step`` and ``jacobians``.
    X : array_like, shape (T + 1, n_x) or (T, n_x)
        Nominal states (a final state, if given, is not used).
    U : array_like, shape (T, n_u)
        Nominal controls.
    c_code : bool
        Let a CasADi dynamics use its C-compiled Jacobians
        (:mod:`~ocskills.control.dynamics.compiled_dynamics`; the same results), or keep
        CasADi's virtual machine (the reference path).

    Returns
    -------
    Linearization
        ``(A (T, n_x, n_x), B (T, n_x, n_u), c (T, n_x))`` with
        ``c_t = f(x_t, u_t) - A_t x_t - B_t u_t``; unpacks as ``A, B, c``.

    Raises
    ------
    ShapeError
        If ``X`` or ``U`` do not match the dynamics' dimensions or each other.
    NonFiniteError
        If an input is not finite.
    DivergenceError
        If the dynamics return non-finite values.
    """
    n_x, n_u = int(dynamics.n_x), int(dynamics.n_u)
    Ua = check_array("U", U, (None, n_u))
    T = Ua.shape[0]
    Xa = check_array("X", X, (None, n_x))
    if Xa.shape[0] not in (T, T + 1):
        raise ShapeError("X", (T + 1, n_x), Xa.shape)
    Xs = Xa[:T]
    if T == 0:  # nothing to linearize (CasADi's batched map refuses n = 0)
        return Linearization(np.zeros((0, n_x, n_x)), np.zeros((0, n_x, n_u)), np.zeros((0, n_x)))
    fast = compiled_dynamics(dynamics)
    if fast is not None:
        F, A, B = fast.linearize(Xs, Ua, c_code)
        with np.errstate(all="ignore"):  # non-finite values are handled below
            c = F - np.einsum("tij,tj->ti", A, Xs) - np.einsum("tij,tj->ti", B, Ua)
        if np.all(np.isfinite(A)) and np.all(np.isfinite(B)) and np.all(np.isfinite(c)):
            return Linearization(A, B, c)
        # non-finite: let the protocol's step / jacobians decide what to raise
    A, B = dynamics.jacobians(Xs, Ua)
    A = np.asarray(A, dtype=np.float64).reshape(T, n_x, n_x)
    B = np.asarray(B, dtype=np.float64).reshape(T, n_x, n_u)
    F = np.asarray(dynamics.step(Xs, Ua), dtype=np.float64).reshape(T, n_x)
    c = F - np.einsum("tij,tj->ti", A, Xs) - np.einsum("tij,tj->ti", B, Ua)
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B)) and np.all(np.isfinite(c))):
        raise DivergenceError("linearization produced non-finite Jacobians or states")
    return Linearization(A, B, c)
