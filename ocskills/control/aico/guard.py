r"""AICO's divergence guard: a Levenberg-Marquardt iteration on the controls (not in the thesis).

Small control costs let a sweep demand very large torques (the torque-limit terms of eq.
(8.17) only become active at the *next* linearization), the simulated mode leaves the region
where the linearization holds, and the following linearizations produce exploding messages
or states (``SolverError`` / ``DivergenceError``). The guard (``guard="on_failure"`` or
``"always"`` of :func:`~ocskills.control.aico.driver.aico`) iterates from the initial trajectory
with
the proximal term ``lambda |u_t - u_hat_t|^2`` (:func:`proximal_prior`) added to the control
prior: a sweep is accepted if it succeeds and (after the first accepted sweep) does not
increase the intrinsic cost ``L``; ``lambda`` starts at ``proximal_weight``, is multiplied by
:data:`PROXIMAL_FACTOR` after a rejected sweep and divided by it after an accepted one (set to
0 below :data:`MIN_PROXIMAL_RATIO` ``* proximal_weight``); convergence needs ``lambda <=
proximal_weight``. The proximal term vanishes at a fixed point, so a converged guarded plan is
a fixed point of Algorithm 2 (on LQ problems the Riccati optimum).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from ocskills.control.aico.sweep import Sweep
from ocskills.core.exceptions import DivergenceError, SolverError
from ocskills.core.types import FloatArray

#: Factor by which the divergence guard raises (rejected sweep) or lowers (accepted) ``lambda``.
PROXIMAL_FACTOR = 10.0
#: The guard gives up when ``lambda`` would exceed this [cost / unit(u)^2].
MAX_PROXIMAL_WEIGHT = 1e12
#: ``lambda`` falls to 0 (the plain sweep) below this fraction of ``proximal_weight``.
MIN_PROXIMAL_RATIO = 1e-4


def proximal_prior(
    H_hat: FloatArray, h: FloatArray, U: FloatArray, lam: float
) -> tuple[FloatArray, FloatArray]:
    r"""Add the proximal term ``lam |u_t - u_hat_t|^2`` to the control prior (eq. (8.17)).

    ``lam (u - u_hat)^T (u - u_hat) = lam u^T u - 2 lam u_hat^T u + const`` in the cost
    convention ``u^T H_hat u - 2 h^T u``, i.e. ``H_hat_t + lam I`` and ``h_t + lam u_hat_t``.
    Its gradient vanishes at ``u = u_hat``, so a fixed point of the regularized iteration
    (``U`` reproduced by the sweep) is one of the plain iteration; only the step length
    changes (the Levenberg-Marquardt damping of the controls).

    Parameters
    ----------
    H_hat, h : ndarray, shape (T, n_u, n_u), (T, n_u)
    U : ndarray, shape (T, n_u)
        Controls ``u_hat_t`` of the current linearization.
    lam : float
        ``lambda`` [cost / unit(u)^2].
    """
    n_u = U.shape[-1]
    return H_hat + lam * np.eye(n_u), h + lam * U


class Iterate(NamedTuple):
    """An iterate of Algorithm 2: the mode, the blended controller, its cost and sweep.

    Attributes
    ----------
    X, U : ndarray, shape (T + 1, n_x), (T, n_u)
        The mode (simulated trajectory).
    o, O : ndarray, shape (T, n_u), (T, n_u, n_x)
        The blended controller ``o_hat``, ``O_hat``.
    L : float
        Intrinsic cost of ``(X, U)``.
    sweep : Sweep or None
        The sweep that produced it (None for the initial trajectory).
    Q : ndarray, shape (T, n_x, n_x)
        Process noise of that sweep.
    """

    X: FloatArray
    U: FloatArray
    o: FloatArray
    O: FloatArray  # noqa: E741 - the thesis' symbol
    L: float
    sweep: Sweep | None
    Q: FloatArray


#: ``hook(index, L, lam, accepted)`` after every sweep of the guard (``L`` NaN for a failed
#: sweep); returning ``True`` stops the iteration.
SweepHook = Callable[[int, float, float, bool], bool]

#: ``step(state, first, lam, index)``: one iteration of Algorithm 2 from ``state`` with the
#: proximal weight ``lam`` (``first``: take the sweep's controller instead of blending).
StepFunction = Callable[[Iterate, bool, float, int], Iterate]


class GuardedRun(NamedTuple):
    """Result of :func:`proximal_iterations`.

    Attributes
    ----------
    state : Iterate
        The last accepted iterate.
    history : list of float
        ``L`` of the start and of every accepted iterate.
    converged : bool
    sweeps : int
        Sweeps so far, ``sweeps_before`` included (rejected ones counted).
    lam : float
        The final proximal weight.
    accepted, rejected : int
        Accepted and rejected sweeps of the guarded run.
    stop_reason : str
        ``"relative_change"`` (converged), ``"max_iterations"``, ``"proximal_weight_overflow"``
        or ``"callback"`` (the hook asked to stop).
    """

    state: Iterate
    history: list[float]
    converged: bool
    sweeps: int
    lam: float
    accepted: int
    rejected: int
    stop_reason: str = "max_iterations"


def settled(L: float, prev: float, tol: float) -> bool:
    """AICO's convergence test ``|L - L_prev| <= tol * max(|L_prev|, 1e-12)``."""
    return abs(L - prev) <= tol * max(abs(prev), 1e-12)


def proximal_iterations(
    step: StepFunction,
    start: Iterate,
    max_iter: int,
    proximal_weight: float,
    tol: float,
    sweeps_before: int = 0,
    *,
    factor: float = PROXIMAL_FACTOR,
    max_weight: float = MAX_PROXIMAL_WEIGHT,
    min_ratio: float = MIN_PROXIMAL_RATIO,
    hook: SweepHook | None = None,
) -> GuardedRun:
    """The Levenberg-Marquardt iteration of the guard (module docstring) from ``start``.

    Parameters
    ----------
    step : StepFunction
        One iteration of Algorithm 2; may raise ``SolverError`` / ``DivergenceError``
        (a rejected sweep).
    start : Iterate
        Initial trajectory (``start.L`` its intrinsic cost).
    max_iter : int
        Budget of sweeps, rejected ones included.
    proximal_weight : float
        Initial ``lambda`` [cost / unit(u)^2].
    tol : float
        Convergence tolerance of :func:`settled`.
    sweeps_before : int
        Sweeps already spent (by an unguarded run); sweep indices continue from there.
    factor, max_weight, min_ratio : float
        :data:`PROXIMAL_FACTOR`, :data:`MAX_PROXIMAL_WEIGHT`, :data:`MIN_PROXIMAL_RATIO`.
    hook : SweepHook, optional
        Called after every sweep; returning ``True`` stops.

    Returns
    -------
    GuardedRun

    Raises
    ------
    DivergenceError
        No sweep was accepted (within the budget, or before ``lambda`` exceeded
        ``max_weight``); chained from the last failure.
    """
    history = [start.L]
    state = start
    lam, rejected, accepted = float(proximal_weight), 0, 0
    iterations = sweeps_before
    converged, stop = False, "max_iterations"
    last: Exception | None = None
    for _ in range(max_iter):
        iterations += 1
        try:
            new = step(state, accepted == 0, lam, iterations - 1)
        except (SolverError, DivergenceError) as err:
            last, ok = err, False
        else:
            ok = accepted == 0 or new.L <= history[-1]
        used = lam
        if not ok:
            rejected += 1
            lam = max(lam * factor, float(proximal_weight))
            asked = hook is not None and hook(iterations, float("nan"), used, False)
            if lam > max_weight:
                stop = "proximal_weight_overflow"
                break
            if asked:
                stop = "callback"
                break
            continue
        done = accepted >= 1 and lam <= proximal_weight and settled(new.L, history[-1], tol)
        state = new
        history.append(new.L)
        accepted += 1
        lam = 0.0 if lam / factor < min_ratio * proximal_weight else lam / factor
        if done:
            converged, stop = True, "relative_change"
        if hook is not None and hook(iterations, new.L, used, True) and not done:
            stop = "callback"
            break
        if done:
            break
    if accepted == 0:
        raise DivergenceError(
            f"AICO diverged and no sweep of the Levenberg-Marquardt guard was accepted "
            f"({iterations} sweeps, last proximal weight {lam:.1e}); last failure: {last}"
        ) from last
    return GuardedRun(state, history, converged, iterations, lam, accepted, rejected, stop)
