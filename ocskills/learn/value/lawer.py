r"""LAWER, locally-advantage-weighted regression (ch. 4.4): AWR-FQI with LWR value functions.

``Q`` is the LWR of eq. (4.15) with the state-action kernel ``w_i(s) w_i^a(a)`` (metric
``diag(D, D_A)``), ``V`` the advantage-weighted LWR of eq. (4.16) on the states (kernel ``D``,
``U = diag(w_i(s) u_i)``), bounded by the local maximum of ``Q`` (ch. 4.4.1), and the policy is
eq. (4.17). The LWR fits are those of :mod:`ocskills.learn.regression.lwr` (ridge towards the
weighted global linear fit in place of the ridge ``sigma I`` of the thesis' footnote). Optional
local forgetting (:mod:`~ocskills.learn.value.forgetting`) thins oversampled regions of the
state-action space after every data collection. The inputs of all fits stay the same during the
``L`` iterations of a run, so the neighbour sets of ``(s_i, a_i)`` (Q-kernel) and of ``s_i``,
``s'_i`` (state kernel) are found once per run, and the Q-fit at the data pairs, whose kernel
weights do not change either, is a precomputed linear map of the targets
(:mod:`~ocskills.learn.regression.lwr_smoother`); the rows of the weighted ``V`` fits are built
once per run too (:func:`~ocskills.learn.regression.lwr_smoother.refit`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.shapes import check_bounds
from ocskills.core.types import FloatArray
from ocskills.learn.regression.lwr import (
    LwrIndex,
    build_index,
    metric_bandwidth,
    neighbour_weights,
    with_targets,
)
from ocskills.learn.regression.lwr_regression import LwrFunction, LwrRegression
from ocskills.learn.regression.lwr_smoother import (
    LwrDesign,
    LwrSmoother,
    build_design,
    build_smoother,
    refit,
    smooth,
)
from ocskills.learn.value.awr import AwrFqi
from ocskills.learn.value.forgetting import keep_mask
from ocskills.learn.value.history import Transitions


def metric_diagonal(name: str, metric: ArrayLike, n: int) -> np.ndarray:
    """The diagonal (n,) of a diagonal positive definite metric given as (n,) or (n, n)."""
    h = metric_bandwidth(metric)
    if h.shape != (n,):
        raise ShapeError(name, (n,), h.shape)
    return np.asarray(1.0 / (2.0 * h**2))


class Lawer(AwrFqi):
    """LAWER (module docstring).

    Parameters
    ----------
    n_s : int
        Observation dimension.
    lower, upper : array_like, shape (n_a,)
        Action bounds.
    D : array_like, shape (n_s,) or (n_s, n_s)
        State metric (diagonal, positive definite), e.g. ``diag(30, 3)`` for the pendulum.
    D_A : array_like, shape (n_a,) or (n_a, n_a)
        Action metric, e.g. ``diag(2)``.
    tau : float
        Greediness of eq. (4.13).
    forget_max_newer : int, optional
        Local forgetting: remove a sample with this many newer samples within
        ``forget_radius`` (``None``: keep all data).
    forget_radius : float
        Radius of the forgetting neighbourhood in kernel bandwidths of ``diag(D, D_A)``.
    neighbours : int, optional
        ``k`` of all LWR fits and kernel sums.
    compiled : bool
        Solve the weighted ``V`` fits, the ``Q`` smoother's sums and the kernel statistics with
        the compiled kernels (default; round-off from the numpy reference arithmetic of
        :func:`~ocskills.learn.regression.lwr_smoother.refit`, ``smooth`` and
        :mod:`~ocskills.learn.value.advantages`).
    **options
        ``value_targets``, ``variance_center``, ``sigma_init``, ``alpha0``, ``threads``,
        ``gamma``, ``iterations``, ``seed`` of :class:`~ocskills.learn.value.awr.AwrFqi`.
    """

    def __init__(
        self,
        n_s: int,
        lower: ArrayLike,
        upper: ArrayLike,
        D: ArrayLike,
        D_A: ArrayLike,
        tau: float = 1.0,
        *,
        forget_max_newer: int | None = None,
        forget_radius: float = 0.5,
        neighbours: int | None = None,
        compiled: bool = True,
        **options: Any,
    ) -> None:
        lo, _ = check_bounds("action", lower, upper)
        d_s = metric_diagonal("D", D, n_s)
        d_a = metric_diagonal("D_A", D_A, lo.shape[0])
        self.q_metric = np.concatenate([d_s, d_a])
        super().__init__(
            n_s, lower, upper, d_s,
            LwrRegression(self.q_metric, neighbours), LwrRegression(d_s, neighbours), tau,
            bound_value=True, neighbours=neighbours, compiled=compiled, **options,
        )
        if forget_max_newer is not None:
            keep_mask(np.zeros((0, 1)), forget_max_newer, forget_radius)  # validates
        self.forget_max_newer = forget_max_newer
        self.forget_radius = float(forget_radius)
        self.lwr_ridge = LwrRegression(d_s).ridge
        self._q_index: LwrIndex | None = None
        self._q_smoother: LwrSmoother | None = None
        self._v_design: LwrDesign | None = None

    def start(self, data: Transitions) -> None:
        """Also index the state-action pairs and find their neighbour sets."""
        super().start(data)
        h_q = metric_bandwidth(self.q_metric)
        inputs = data.state_actions
        self._v_design = None  # built at the first V fit, reused for the L iterations
        self._q_index = build_index(inputs, np.zeros((data.n, 1)), h_q)
        near = neighbour_weights(self._q_index, inputs / h_q, k=self.neighbours,
                                 workers=self.threads)
        self._q_smoother = build_smoother(self._q_index, inputs, inputs, *near, self.lwr_ridge)

    def fit_q(self, data: Transitions, targets: FloatArray) -> FloatArray:
        """LWR ``Q_{k+1}`` of eq. (4.15) at the data pairs (precomputed smoother)."""
        if self._q_index is None or self._q_smoother is None:
            raise ConfigError("Lawer.fit_q needs start(data) first (FittedQIteration.fit)")
        index = with_targets(self._q_index, data.state_actions, targets[:, None])
        self.q = LwrFunction(index, self.neighbours, self.lwr_ridge)
        return smooth(self._q_smoother, targets, self.compiled, index.prior)

    def fit_v(self, data: Transitions, values: FloatArray, weights: FloatArray) -> FloatArray:
        """Weighted LWR ``V_{k+1}`` of eq. (4.16) at ``[s_i; s'_i]``, cached neighbour sets."""
        if self._index is None or self._near is None:
            raise ConfigError("Lawer.fit_v needs start(data) first (FittedQIteration.fit)")
        if self._v_design is None:
            self._v_design = build_design(self._index, data.states, self._queries, *self._near)
        index = with_targets(self._index, data.states, values[:, None], weights)
        self.v = LwrFunction(index, self.neighbours, self.lwr_ridge)
        return refit(self._v_design, values, weights, self.lwr_ridge, self.compiled, index.prior)

    def forget(self) -> None:
        """Thin oversampled regions of the history (local forgetting)."""
        if self.forget_max_newer is None or len(self.history) == 0:
            return
        data = self.history.data
        scaled = data.state_actions / metric_bandwidth(self.q_metric)
        mask = keep_mask(scaled, self.forget_max_newer, self.forget_radius)
        if not np.any(mask):
            raise ConfigError("local forgetting would remove every sample")
        self.history.keep(mask)
