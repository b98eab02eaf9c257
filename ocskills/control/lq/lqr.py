r"""Infinite-horizon LQR through python-control, and linearization at an equilibrium.

Continuous time (:func:`lqr`), ``\dot x = A x + B u``, and discrete time (:func:`dlqr`),
``x_{t+1} = A x_t + B u_t``, both minimizing

.. math:: J = \int_0^\infty \text{or} \sum_{t=0}^\infty
          x^T Q x + u^T R u + 2 x^T N u

(the thesis' convention, no factor 1/2). The optimal law is ``u = -K x`` with
``K = R^{-1} (B^T S + N^T)`` (continuous) or ``K = (R + B^T S B)^{-1} (B^T S A + N^T)``
(discrete), ``S`` the stabilizing solution of the algebraic Riccati equation. Note the sign:
the :class:`~ocskills.control.plan.Plan` convention ``u = k + K x`` corresponds to
:attr:`LqrResult.feedback` ``= -K``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ocskills.core.exceptions import ConfigError, ShapeError, SolverError
from ocskills.core.protocols import Dynamics
from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray


@dataclass(frozen=True)
class LqrResult:
    """Infinite-horizon LQR solution.

    Attributes
    ----------
    K : ndarray, shape (n_u, n_x)
        Gain of ``u = -K x`` (python-control's convention).
    S : ndarray, shape (n_x, n_x)
        Stabilizing solution of the algebraic Riccati equation; the optimal cost from ``x_0``
        is ``x_0^T S x_0``.
    eigenvalues : ndarray, shape (n_x,)
        Closed-loop eigenvalues of ``A - B K`` (complex).
    discrete : bool
        Whether the result is for discrete-time dynamics.
    """

    K: FloatArray
    S: FloatArray
    eigenvalues: NDArray[np.complex128]
    discrete: bool

    @property
    def feedback(self) -> FloatArray:
        """``-K``: the gain in the package convention ``u = k + K x``."""
        return -self.K

    @property
    def stable(self) -> bool:
        """Whether the closed loop is asymptotically stable."""
        if self.discrete:
            return bool(np.all(np.abs(self.eigenvalues) < 1.0))
        return bool(np.all(self.eigenvalues.real < 0.0))


def _matrices(
    A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike, N: ArrayLike | None
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    Aa = check_array("A", A, ndim=2)
    n_x = Aa.shape[0]
    Aa = check_array("A", Aa, (n_x, n_x))
    Ba = np.asarray(B, dtype=np.float64)
    if Ba.ndim == 1 and Ba.shape[0] == n_x:
        Ba = Ba.reshape(n_x, 1)
    Ba = check_array("B", Ba, (n_x, None))
    n_u = Ba.shape[1]
    Qa = check_array("Q", Q, (n_x, n_x))
    Ra = check_array("R", np.atleast_2d(np.asarray(R, dtype=np.float64)), (n_u, n_u))
    Na = np.zeros((n_x, n_u)) if N is None else check_array("N", N, (n_x, n_u))
    if not np.allclose(Qa, Qa.T) or np.linalg.eigvalsh(0.5 * (Qa + Qa.T)).min() < -1e-12:
        raise ConfigError("Q must be symmetric positive semi-definite")
    if not np.allclose(Ra, Ra.T) or np.linalg.eigvalsh(0.5 * (Ra + Ra.T)).min() <= 0.0:
        raise ConfigError("R must be symmetric positive definite")
    return Aa, Ba, Qa, Ra, Na


def _solve(
    fn: Callable[..., tuple[ArrayLike, ArrayLike, ArrayLike]],
    discrete: bool,
    A: ArrayLike,
    B: ArrayLike,
    Q: ArrayLike,
    R: ArrayLike,
    N: ArrayLike | None,
) -> LqrResult:
    """python-control's ``fn`` (``lqr`` or ``dlqr``) on checked matrices, its result checked."""
    import control  # lazily: python-control (with scipy.signal) costs seconds to import

    Aa, Ba, Qa, Ra, Na = _matrices(A, B, Q, R, N)
    kind = "dlqr" if discrete else "lqr"
    try:
        K, S, E = fn(Aa, Ba, Qa, Ra, Na)
    except control.ControlDimension as exc:
        raise ShapeError(f"{kind} matrices", Aa.shape, Ba.shape) from exc
    except (ValueError, np.linalg.LinAlgError, control.ControlArgument) as exc:
        raise SolverError(
            f"{kind} failed: {exc}; (A, B) must be stabilizable and (Q, A) detectable "
            "(no unobservable modes on the stability boundary)"
        ) from exc
    res = LqrResult(
        K=np.asarray(K, dtype=np.float64),
        S=np.asarray(S, dtype=np.float64),
        eigenvalues=np.asarray(E, dtype=np.complex128),
        discrete=discrete,
    )
    if not (np.all(np.isfinite(res.K)) and np.all(np.isfinite(res.S))) or not res.stable:
        raise SolverError(
            f"{kind} returned no stabilizing solution (closed-loop eigenvalues {res.eigenvalues})"
        )
    return res


def lqr(
    A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike, N: ArrayLike | None = None
) -> LqrResult:
    """Continuous-time infinite-horizon LQR (python-control ``lqr``).

    Parameters
    ----------
    A : array_like, shape (n_x, n_x)
    B : array_like, shape (n_x, n_u) (or (n_x,) for one input)
    Q : array_like, shape (n_x, n_x)
        Symmetric positive semi-definite state weight.
    R : array_like, shape (n_u, n_u)
        Symmetric positive definite control weight.
    N : array_like, shape (n_x, n_u), optional
        Cross weight.

    Raises
    ------
    ShapeError
        Incompatible matrix shapes.
    ConfigError
        ``Q`` not PSD or ``R`` not PD.
    SolverError
        No stabilizing solution (e.g. ``(A, B)`` not stabilizable).
    """
    import control  # lazily, as in _solve

    return _solve(control.lqr, False, A, B, Q, R, N)


def dlqr(
    A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike, N: ArrayLike | None = None
) -> LqrResult:
    """Discrete-time infinite-horizon LQR (python-control ``dlqr``); arguments as :func:`lqr`."""
    import control  # lazily, as in _solve

    return _solve(control.dlqr, True, A, B, Q, R, N)


def linearize(
    dynamics: Dynamics, x: ArrayLike, u: ArrayLike, *, equilibrium_tol: float | None = 1e-6
) -> tuple[FloatArray, FloatArray]:
    """``(A, B) = (df/dx, df/du)`` of discrete dynamics at ``(x, u)``, for :func:`dlqr`.

    Parameters
    ----------
    dynamics : Dynamics
        Any discrete-time model.
    x : array_like, shape (n_x,)
    u : array_like, shape (n_u,)
    equilibrium_tol : float or None
        Require ``||f(x, u) - x||_inf <= equilibrium_tol`` (a fixed point); ``None`` skips it.

    Raises
    ------
    ConfigError
        ``(x, u)`` is not an equilibrium within the tolerance.
    """
    xv = check_array("x", x, (dynamics.n_x,))
    uv = check_array("u", u, (dynamics.n_u,))
    if equilibrium_tol is not None:
        res = float(np.max(np.abs(np.asarray(dynamics.step(xv, uv)) - xv)))
        if res > equilibrium_tol:
            raise ConfigError(
                f"(x, u) is not an equilibrium: ||f(x, u) - x||_inf = {res:.3g} > "
                f"{equilibrium_tol:g}; pass equilibrium_tol=None to linearize anyway"
            )
    A, B = dynamics.jacobians(xv, uv)
    return (
        np.asarray(A, dtype=np.float64).reshape(dynamics.n_x, dynamics.n_x),
        np.asarray(B, dtype=np.float64).reshape(dynamics.n_x, dynamics.n_u),
    )
