r"""Imitation learning for DMPs: weights by (ridge) regression of the target forcing term.

For a demonstration ``y_t, yd_t, ydd_t`` (``t = 0 .. T``, step ``dt``) with start ``y0 = y_0``
and goal ``g = y_T`` (or a given goal, e.g. when the demonstration stops before it settles) the
transformation system (:mod:`ocskills.movement.dmp.primitive`) is solved for the
forcing term it would need at every sample (Schaal et al. 2003):

.. math:: F_t = \tau^2 \ddot y_t - \alpha_z (\beta_z (g - y_t) - \tau \dot y_t)
          \;[+\, \alpha_z \beta_z (g - y_0) s_t \text{ (pastor)}],

and ``F_t = a phi(s_t) . w`` with ``a = g - y0`` (schaal) or ``a = 1`` (pastor,
schaal-unscaled). The weights of each DoF minimize

.. math:: \sum_t (F_{t,d} - a_d \phi(s_t)^T w_d)^2 + \lambda \|w_d\|^2,

a linear least-squares (ridge) problem; several demonstrations (each with its own start, goal
and length) are stacked row-wise. Derivatives missing from a demonstration are second-order
central finite differences (``numpy.gradient``, one-sided at the ends).

Note: the forcing term decays with the phase, ``f ~ s``; a demonstration much longer than a few
``tau / alpha_s`` cannot be reproduced at its end (there ``f`` has no authority).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ConfigError
from ocskills.core.shapes import FloatArray, check_array, holds_text
from ocskills.movement.dmp.primitive import DmpConfig, _check_dt, forcing_features, phase


class ImitationResult(NamedTuple):
    """Result of :func:`imitate`.

    Attributes
    ----------
    weights : ndarray, shape (n_dofs, n_basis)
        Fitted forcing term weights ``w``.
    starts, goals : ndarray, shape (n_demos, n_dofs)
        ``y0`` and ``g`` of each demonstration.
    forcing_rms_error : ndarray, shape (n_dofs,)
        Root mean square residual of the regression, in units of ``F`` ([unit]).
    """

    weights: FloatArray
    starts: FloatArray
    goals: FloatArray
    forcing_rms_error: FloatArray


def demonstration_derivatives(y: ArrayLike, dt: float) -> tuple[FloatArray, FloatArray]:
    """``yd``, ``ydd`` (T + 1, n_dofs) of positions ``y`` (T + 1, n_dofs) by finite differences.

    Second-order central differences (``numpy.gradient`` with ``edge_order=2``), ``dt`` [s].
    ``yd`` is second-order accurate everywhere; ``ydd``, the differences of ``yd``, is
    second-order inside but only first-order at the two end samples (its end error halves
    with ``dt``).
    """
    dt = _check_dt(dt)
    ya = check_array("y", y, ndim=2)
    if ya.shape[0] < 3:
        raise ConfigError(f"a demonstration needs at least 3 samples, got {ya.shape[0]}")
    yd = np.gradient(ya, dt, axis=0, edge_order=2)
    return yd, np.gradient(yd, dt, axis=0, edge_order=2)


def target_forcing(
    y: FloatArray, yd: FloatArray, ydd: FloatArray, s: FloatArray, config: DmpConfig,
    goal: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Target ``F`` (T + 1, n_dofs) and amplitude ``a`` (n_dofs,) of one demonstration.

    ``F_t = a phi(s_t) . w`` is what the transformation system needs to follow the
    demonstration exactly (see the module docstring); ``s`` (T + 1,) is the phase; the goal
    defaults to the last sample ``y[-1]``.
    """
    start = y[0]
    goal = y[-1] if goal is None else goal
    tau, az, bz = config.tau, config.alpha_z, config.beta_z
    F = tau**2 * ydd - az * (bz * (goal - y) - tau * yd)
    if config.form == "pastor":
        F = F + az * bz * (goal - start) * s[:, None]
    amplitude = goal - start if config.form == "schaal" else np.ones_like(start)
    return F, amplitude


def _as_list(value: Any) -> list[Any] | None:
    """One demonstration (2-D) -> ``[it]``; a stack (3-D) or ragged sequence -> a list."""
    if value is None:
        return None
    if isinstance(value, str | bytes):
        return [value]  # refused with its name by check_array
    if holds_text(value):  # numpy would parse "0.5" as a number: keep the entries as given
        return list(value)
    if not isinstance(value, np.ndarray):
        try:
            value = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):  # ragged: demonstrations of different lengths
            return list(value)
    return [value] if value.ndim == 2 else list(value)


def imitate(
    demonstrations: ArrayLike | Sequence[ArrayLike],
    dt: float,
    config: DmpConfig,
    velocities: ArrayLike | Sequence[ArrayLike] | None = None,
    accelerations: ArrayLike | Sequence[ArrayLike] | None = None,
    regularization: float = 1e-8,
    goals: ArrayLike | None = None,
) -> ImitationResult:
    """Fit the forcing term weights to one or several demonstrations.

    Parameters
    ----------
    demonstrations : array_like, shape (T + 1, n_dofs), or sequence of such arrays
        Demonstrated positions sampled at ``dt``, starting at ``t = 0``; lengths may differ.
    dt : float
        Sampling step [s].
    config : DmpConfig
        DMP constants and form (the weights fit this form only).
    velocities, accelerations : array_like or sequence, optional
        ``yd`` and ``ydd`` of each demonstration (same shapes); finite differences if missing.
    regularization : float
        Ridge coefficient ``lambda >= 0`` (on ``phi`` features of magnitude <= 1).
    goals : array_like, shape (n_demos, n_dofs), optional
        Goal ``g`` of each demonstration (default: its last sample).

    Returns
    -------
    ImitationResult
        Weights (n_dofs, n_basis), the demonstrations' starts and goals, the regression residual.

    Raises
    ------
    ShapeError, NonFiniteError
        Inconsistent shapes or non-finite samples.
    ConfigError
        Bad ``dt``, ``regularization`` or too short a demonstration.
    """
    dt = _check_dt(dt)
    if not (np.isfinite(regularization) and regularization >= 0):
        raise ConfigError(f"regularization must be finite and >= 0, got {regularization!r}")
    demos = _as_list(demonstrations)
    if not demos:
        raise ConfigError("imitate needs at least one demonstration")
    vels = _as_list(velocities)
    accs = _as_list(accelerations)
    for name, seq in (("velocities", vels), ("accelerations", accs)):
        if seq is not None and len(seq) != len(demos):
            raise ConfigError(f"{name} must hold one array per demonstration "
                              f"({len(demos)}), got {len(seq)}")
    first = check_array("demonstrations[0]", demos[0], ndim=2)
    n_dofs, K = first.shape[1], config.n_basis
    goal_arr = None if goals is None else check_array("goals", goals, (len(demos), n_dofs))
    gram = np.zeros((n_dofs, K, K))
    rhs = np.zeros((n_dofs, K))
    rows: list[tuple[FloatArray, FloatArray, FloatArray]] = []
    starts: list[FloatArray] = []
    goal_list: list[FloatArray] = []
    for i, demo in enumerate(demos):
        y = check_array(f"demonstrations[{i}]", demo, (None, n_dofs))
        if y.shape[0] < 3:
            raise ConfigError(f"demonstration {i} needs at least 3 samples, got {y.shape[0]}")
        yd = check_array(f"velocities[{i}]", vels[i], y.shape) if vels is not None \
            else np.gradient(y, dt, axis=0, edge_order=2)
        ydd = check_array(f"accelerations[{i}]", accs[i], y.shape) if accs is not None \
            else np.gradient(yd, dt, axis=0, edge_order=2)
        s = phase(np.arange(y.shape[0]) * dt, config.alpha_s, config.tau)
        phi = forcing_features(s, config.centers, config.widths)  # (T + 1, K)
        g = y[-1] if goal_arr is None else goal_arr[i]
        F, a = target_forcing(y, yd, ydd, s, config, g)
        gram += a[:, None, None] ** 2 * (phi.T @ phi)[None]
        rhs += a[:, None] * (F.T @ phi)
        rows.append((phi, F, a))
        starts.append(y[0])
        goal_list.append(g)
    gram += regularization * np.eye(K)[None]
    weights = np.asarray(np.linalg.solve(gram, rhs[..., None])[..., 0], dtype=np.float64)
    sq, count = np.zeros(n_dofs), 0
    for phi, F, a in rows:
        sq += np.sum((F - a * (phi @ weights.T)) ** 2, axis=0)
        count += F.shape[0]
    return ImitationResult(weights, np.array(starts), np.array(goal_list), np.sqrt(sq / count))

