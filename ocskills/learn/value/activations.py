r"""Optimized LAWER (Sec. 7.4.2): the activations ``u_i`` by gradient ascent, eqs. (7.6)-(7.9).

The greedy policy of eq. (7.6), with the states linked by the kernel ``w_ij``, becomes the
activation constraint ``sum_j w_ij u_j = eta`` for every data state (eq. (7.7)) and
``0 <= u_j <= 1``. It is solved by maximizing

.. math:: C = \frac{1}{Z} \sum_j u_j A_j
              - \lambda \sum_i \frac{(\sum_j w_{ij} u_j - \eta)^2}{\sum_j w_{ij}},
          \qquad Z = \frac{1}{N}\sum_i |Q(s_i, a_i)|,

eq. (7.8) (``A_j = Q(s_j, a_j) - V(s_j)``), by gradient ascent with the gradient of eq. (7.9),

.. math:: \frac{dC}{du_k} = \frac{A_k}{Z}
          - 2\lambda \sum_i \frac{\sum_j w_{ij} u_j - \eta}{\sum_j w_{ij}}\, w_{ik},

a learning rate that moves the largest activation by ``max_step`` (0.01) and clipping to
``[0, 1]`` after every step (:func:`activation_step`; the steps between two refreshes run as
one compiled call, :mod:`~ocskills.learn.value.activation_kernel`, with the same results bit for
bit). :func:`optimize_activations` runs
``N_opt`` steps and every ``M_opt`` steps (from step 0) asks a ``refresh`` callback for new
advantages and kernel computed with the current ``u`` (``V(s_i)`` refitted with the weights
``u``; with tree kernels also the kernel refitted to the new ``V``). The exploration
activations ``u_exp`` are the same optimization with ``eta = eta_exp``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from scipy import sparse

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray

#: Readings of the start of the gradient ascent (README, "Motion templates (ch. 7)").
ACTIVATION_STARTS = ("uniform", "ones")
#: Readings of "the maximum change of an activation is fixed to 0.01" (:func:`activation_step`).
STEP_RULES = ("projected", "raw")


class ActivationProblem(NamedTuple):
    """The data of eq. (7.8) for ``N`` samples.

    Attributes
    ----------
    advantages : ndarray, shape (N,)
        ``A_j = Q(s_j, a_j) - V(s_j)``.
    kernel : sparse matrix, shape (N, N)
        ``w_ij`` between the data states.
    z : float
        ``Z = sum_i |Q(s_i, a_i)| / N`` (> 0).
    rowsum : ndarray, shape (N,)
        ``sum_j w_ij`` (> 0: every state is similar to itself).
    """

    advantages: FloatArray
    kernel: sparse.csr_matrix
    z: float
    rowsum: FloatArray


def make_problem(
    q_values: FloatArray, v_values: FloatArray, kernel: sparse.spmatrix
) -> ActivationProblem:
    """:class:`ActivationProblem` from ``Q(s_i, a_i)``, ``V(s_i)`` (N,) and ``w_ij`` (N, N).

    Raises
    ------
    ShapeError, NonFiniteError
        Mismatched or non-finite inputs.
    """
    q = check_array("Q values", q_values, (None,))
    v = check_array("V values", v_values, q.shape)
    if kernel.shape != (q.shape[0], q.shape[0]):
        raise ShapeError("activation kernel", (q.shape[0], q.shape[0]), kernel.shape)
    w = sparse.csr_matrix(kernel)
    rowsum = np.asarray(w.sum(axis=1)).reshape(-1)
    if np.any(rowsum <= 0):
        raise ConfigError("every row of the activation kernel needs a positive sum")
    z = float(np.mean(np.abs(q))) if q.size else 1.0
    return ActivationProblem(q - v, w, z if z > 0 else 1.0, rowsum)


def activation_objective(
    u: FloatArray, problem: ActivationProblem, eta: float, lam: float
) -> float:
    """``C`` of eq. (7.8) at activations ``u`` (N,)."""
    err = problem.kernel @ u - eta
    return float(u @ problem.advantages / problem.z - lam * np.sum(err**2 / problem.rowsum))


def activation_gradient(
    u: FloatArray, problem: ActivationProblem, eta: float, lam: float
) -> FloatArray:
    """``dC/du`` of eq. (7.9), shape (N,)."""
    w = problem.kernel
    err = (w @ u - eta) / problem.rowsum
    return np.asarray(problem.advantages / problem.z - 2.0 * lam * (w.T @ err))


def activation_step(
    u: FloatArray, gradient: FloatArray, max_step: float = 0.01, rule: str = "projected"
) -> FloatArray:
    """``clip(u + (max_step / max|g'|) g', 0, 1)``: one ascent step of eq. (7.9).

    ``rule="projected"``: ``g'`` is the gradient without the entries that push an activation
    already at 0 or 1 out of ``[0, 1]`` (the largest actual change is ``max_step``);
    ``"raw"``: ``g' = g`` (the largest entry may be one that clipping then cancels). A zero
    ``g'`` leaves ``u`` unchanged.
    """
    if rule not in STEP_RULES:
        raise ConfigError(f"unknown step rule {rule!r}; valid: {', '.join(STEP_RULES)}")
    g = gradient
    if rule == "projected":
        g = np.where(((u <= 0.0) & (g < 0.0)) | ((u >= 1.0) & (g > 0.0)), 0.0, g)
    g_max = float(np.max(np.abs(g))) if g.size else 0.0
    if g_max == 0.0:
        return np.clip(u, 0.0, 1.0)
    return np.clip(u + (max_step / g_max) * g, 0.0, 1.0)


def initial_activations(kernel: sparse.spmatrix, eta: float, start: str = "uniform") -> FloatArray:
    """Start of the ascent of eq. (7.8).

    Parameters
    ----------
    kernel : sparse matrix, shape (N, N)
        Non-negative kernel ``w_ij``.
    eta : float
        Target summed activation, finite and ``> 0``.
    start : {"uniform", "ones"}
        ``"uniform"``: ``u_i = eta / sum_j w_ij`` clipped to [0, 1] (1 on an empty row);
        ``"ones"``: all 1.

    Returns
    -------
    u : ndarray, shape (N,)

    Raises
    ------
    ConfigError
        Unknown ``start``, or ``eta`` not finite and positive.
    """
    if not (np.isfinite(eta) and eta > 0):
        raise ConfigError(f"eta must be finite and > 0, got {eta}")
    if start not in ACTIVATION_STARTS:
        raise ConfigError(
            f"unknown activation start {start!r}; valid: {', '.join(ACTIVATION_STARTS)}"
        )
    n = kernel.shape[0]
    if start == "ones":
        return np.ones(n)
    rowsum = np.asarray(kernel.sum(axis=1)).reshape(-1)
    return np.asarray(np.clip(eta / np.where(rowsum > 0, rowsum, 1.0), 0.0, 1.0))


def optimize_activations(
    u0: FloatArray,
    refresh: Callable[[FloatArray], ActivationProblem],
    eta: float = 1.0,
    lam: float = 0.025,
    n_opt: int = 1000,
    m_opt: int = 100,
    max_step: float = 0.01,
    on_step: Callable[[int, FloatArray, ActivationProblem], None] | None = None,
    rule: str = "projected",
) -> tuple[FloatArray, ActivationProblem]:
    """``N_opt`` ascent steps on eq. (7.8), the problem refreshed every ``M_opt`` steps.

    Parameters
    ----------
    u0 : ndarray, shape (N,)
        Start activations in [0, 1].
    refresh : callable
        ``refresh(u) -> ActivationProblem`` (advantages and kernel with ``V`` refitted with
        ``u``); called at steps 0, ``M_opt``, ``2 M_opt``, ...
    eta : float
        Target summed activation (1; ``eta_exp`` for the exploration activations).
    lam : float
        ``lambda >= 0`` (0.025 in Sec. 7.5.1.1).
    n_opt, m_opt : int
        ``N_opt >= 0`` steps, refresh period ``M_opt >= 1`` (1000 and 100 in the thesis).
    max_step : float
        Largest change of an activation per step (0.01).
    on_step : callable, optional
        ``on_step(k, u, problem)`` after every step ``k`` (then the steps run in Python;
        without it in the compiled kernel, with the same results).
    rule : {"projected", "raw"}
        Step-size rule of :func:`activation_step`.

    Returns
    -------
    u : ndarray, shape (N,)
        The activations after the last step.
    problem : ActivationProblem
        The last refreshed problem.

    Raises
    ------
    ConfigError
        Bad schedule, ``eta``, ``lam`` or ``max_step`` not finite, ``eta <= 0``,
        ``lam < 0``, ``max_step <= 0``, or ``u0`` outside [0, 1].
    """
    if n_opt < 0 or m_opt < 1:
        raise ConfigError(f"need N_opt >= 0 and M_opt >= 1, got {n_opt}, {m_opt}")
    if not (np.isfinite(eta) and eta > 0 and np.isfinite(lam) and lam >= 0
            and np.isfinite(max_step) and max_step > 0):
        raise ConfigError(
            f"need finite eta > 0, lambda >= 0, max_step > 0; got {eta}, {lam}, {max_step}"
        )
    u = check_array("activations", u0, (None,)).copy()
    if np.any((u < 0) | (u > 1)):
        raise ConfigError("start activations must lie in [0, 1]")
    if rule not in STEP_RULES:
        raise ConfigError(f"unknown step rule {rule!r}; valid: {', '.join(STEP_RULES)}")
    problem = refresh(u)
    k = 0
    while k < n_opt:
        if k > 0 and k % m_opt == 0:
            problem = refresh(u)
        if on_step is None:  # the steps up to the next refresh in one compiled call
            stop = min(n_opt, (k // m_opt + 1) * m_opt)
            u = _compiled_steps(u, problem, eta, lam, max_step, rule, stop - k)
            k = stop
            continue
        u = activation_step(u, activation_gradient(u, problem, eta, lam), max_step, rule)
        on_step(k, u, problem)
        k += 1
    return u, problem


def _compiled_steps(u: FloatArray, problem: ActivationProblem, eta: float, lam: float,
                    max_step: float, rule: str, n_steps: int) -> FloatArray:
    """``n_steps`` of :func:`activation_step` on :func:`activation_gradient`, bit for bit."""
    from ocskills.learn.value.activation_kernel import ascent_steps

    w = problem.kernel
    return np.asarray(ascent_steps(
        np.ascontiguousarray(u, dtype=np.float64), w.indptr, w.indices,
        np.ascontiguousarray(w.data, dtype=np.float64), problem.advantages, float(problem.z),
        problem.rowsum, float(eta), 2.0 * lam, float(max_step), rule == "projected",
        int(n_steps)))
