r"""LAWER for one motion template (Sec. 7.4): ``Q^p``, ``V^p`` and the parameter policy ``pi_p``.

On the template's data set ``H^p = {(s_i, w_i, Q~_i)}`` (states, parameters in the box ``W_p``,
SMDP targets of eq. (7.4)) one fit

1. computes ``Q^p(s_i, w_i)`` by LWR with the kernel ``w_ij^S w_ij^W`` (state kernel times the
   Gaussian parameter kernel ``exp(-(w_i - w_j)^T D_W (w_i - w_j))``);
2. finds the activations ``u`` of optimized LAWER (eqs. (7.7)-(7.9),
   :mod:`~ocskills.learn.value.activations`), refreshing every ``M_opt`` steps
   ``V^p(s_i)`` = the LWR of the targets with the weights ``w_ij^S u_j`` (bounded by the local
   maximum of the targets, ch. 4.4.1) and, for the tree kernel, the kernel itself refitted to
   the new ``V^p`` (eq. (7.5));
3. keeps ``u`` for the next FQI iteration on the same data (warm start).

:meth:`TemplateLawer.fit_policy` (after the last iteration) adds the exploration activations
``u_exp`` (``eta = eta_exp``) and the Gaussian parameter policy of eq. (4.17),
``pi_p(w | s) = N(mu(s), diag(sigma^2(s)))``: ``mu`` the LWR of the parameters with the weights
``w_ij^S u_j``, ``sigma^2(s) = (alpha_0 sigma_init^2 + sum_j w_j^S(s) u_exp,j (w_j - mu(s_j))^2)
/ (alpha_0 + sum_j w_j^S(s) u_exp,j)``; parameters are clipped to ``W_p``. Before any data the
policy is the initial ``N(mean_init, sigma_init^2)``. The state kernel is either the Gaussian
``exp(-(s_i - s)^T D (s_i - s))`` (``kernel="gauss"``) or the tree kernel (``"tree"``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy import sparse

from ocskills.core.exceptions import BoundsError, ConfigError, UnknownNameError
from ocskills.core.shapes import check_array, check_bounds
from ocskills.core.types import FloatArray
from ocskills.learn.regression.kernel_lwr import (
    LwrData,
    gaussian_kernel_matrix,
    kernel_lwr,
    kernel_mean,
    local_max,
    lwr_at,
    lwr_data,
)
from ocskills.learn.regression.tree_kernel import TreeKernel, fit_tree_kernel
from ocskills.learn.value.activations import (
    ACTIVATION_STARTS,
    STEP_RULES,
    ActivationProblem,
    initial_activations,
    make_problem,
    optimize_activations,
)
from ocskills.learn.value.awr import VALUE_TARGETS

#: State kernels of the template models.
STATE_KERNELS = ("tree", "gauss")
#: Threshold of the local maximum bounding ``V^p`` (ch. 4.4.1).
BOUND_THRESHOLD = 1e-3
#: Readings of ``Q(s_j, a_j)`` in the advantages of eq. (7.8) (:class:`TemplateLawerSettings`).
ADVANTAGE_Q = ("fitted", "targets")
#: Values of ``V^p`` at states without data of the template nearby (:class:`TemplateLawerSettings`).
UNSUPPORTED_VALUES = ("extrapolate", "worst")


@dataclass(frozen=True)
class TemplateLawerSettings:
    """Settings of :class:`TemplateLawer` (thesis values of Sec. 7.5.1.1 as defaults).

    Attributes
    ----------
    kernel : {"tree", "gauss"}
        State kernel.
    state_metric : tuple of float
        ``D`` of the Gaussian state kernel (e.g. ``(30, 3)``; ``(30, 3, 1)`` for m2/m4).
    param_metric : tuple of float
        ``D_W`` of the parameter kernel of ``Q^p`` (one entry per parameter).
    lam : float
        ``lambda`` of eq. (7.8) (0.025).
    eta_exp : float
        ``eta`` of the exploration activations (20; 25 for the 2-link tasks).
    n_opt, m_opt : int
        Ascent steps and refresh period (1000, 100).
    max_step : float
        Largest activation change per step (0.01).
    n_trees, k_split, n_min : int
        ``M``, ``K``, ``n_min`` of the tree kernel (80, 20, 7).
    tree_backend : {"compiled", "sklearn"}
        Who grows the extra-trees (:func:`~ocskills.learn.regression.fit_tree_kernel`).
    alpha0 : float
        Weight of ``sigma_init^2`` in the policy variance (3, as in ch. 4).
    bound_value : bool
        Bound ``V^p`` by the local maximum of the values it is regressed on.
    value_targets : {"fitted", "targets"}
        ``V^p`` regresses the fitted ``Q^p(s_i, w_i)`` (the advantages ``Q^p - V^p`` then
        compare like with like) or the targets ``Q~_i`` (as ch. 4's LAWER by default).
    advantage_q : {"fitted", "targets"}
        ``Q(s_j, a_j)`` of the advantages ``Q - V^p`` in eq. (7.8): the LWR fit ``Q^p(s_j, w_j)``
        or the sample's own target ``Q~_j``.
    unsupported : {"extrapolate", "worst"}
        ``V^p`` at a state ``s`` without support, i.e. no data state with
        ``exp(-(s_i - s)^T D (s_i - s)) > 0.001`` (``D = state_metric``, the threshold of
        eq. (4.16)'s bound): the kernel's estimate (``"extrapolate"``; with the tree kernel the
        values of the far samples sharing its leaves) or the worst target ``min_i Q~_i`` of the
        template (``"worst"``).
    start : {"uniform", "ones"}
        Start of the first ascent (:func:`~ocskills.learn.value.activations.initial_activations`).
    step_rule : {"projected", "raw"}
        Step-size rule of :func:`~ocskills.learn.value.activations.activation_step`.
    warm_start : bool
        Start each FQI iteration's ascent from the previous iteration's ``u`` (same data).
    seed : int
        Seed of the tree randomization.
    """

    kernel: str = "tree"
    state_metric: tuple[float, ...] = (30.0, 3.0)
    param_metric: tuple[float, ...] = (1.0,)
    lam: float = 0.025
    eta_exp: float = 20.0
    n_opt: int = 1000
    m_opt: int = 100
    max_step: float = 0.01
    n_trees: int = 80
    k_split: int = 20
    n_min: int = 7
    tree_backend: str = "compiled"
    alpha0: float = 3.0
    bound_value: bool = True
    value_targets: str = "fitted"
    advantage_q: str = "fitted"
    unsupported: str = "extrapolate"
    start: str = "uniform"
    step_rule: str = "projected"
    warm_start: bool = True
    seed: int = 0

    def __post_init__(self) -> None:
        if self.kernel not in STATE_KERNELS:
            raise UnknownNameError("state kernel", self.kernel, STATE_KERNELS)
        if self.value_targets not in VALUE_TARGETS:
            raise UnknownNameError("value target", self.value_targets, VALUE_TARGETS)
        if self.advantage_q not in ADVANTAGE_Q:
            raise UnknownNameError("advantage Q reading", self.advantage_q, ADVANTAGE_Q)
        if self.unsupported not in UNSUPPORTED_VALUES:
            raise UnknownNameError("unsupported value", self.unsupported, UNSUPPORTED_VALUES)
        if self.start not in ACTIVATION_STARTS:
            raise UnknownNameError("activation start", self.start, ACTIVATION_STARTS)
        if self.step_rule not in STEP_RULES:
            raise UnknownNameError("step rule", self.step_rule, STEP_RULES)
        if not (self.lam >= 0 and self.eta_exp > 0 and self.max_step > 0 and self.alpha0 >= 0):
            raise ConfigError(
                f"need lambda >= 0, eta_exp > 0, max_step > 0, alpha0 >= 0; got {self.lam}, "
                f"{self.eta_exp}, {self.max_step}, {self.alpha0}"
            )
        if self.n_opt < 0 or self.m_opt < 1:
            raise ConfigError(f"need N_opt >= 0 and M_opt >= 1, got {self.n_opt}, {self.m_opt}")
        if any(d <= 0 for d in (*self.state_metric, *self.param_metric)):
            raise ConfigError("kernel metrics must be > 0")


@dataclass(frozen=True)
class TemplateFit:
    """The state of a fitted :class:`TemplateLawer` on its ``N`` samples.

    Attributes
    ----------
    states, params, targets : ndarray, shapes (N, n), (N, k), (N,)
        ``s_i``, ``w_i``, ``Q~_i``.
    regressed : ndarray, shape (N,)
        The values ``V^p`` is regressed on (``Q~_i`` or ``Q^p(s_i, w_i)``, ``value_targets``).
    activations : ndarray, shape (N,)
        ``u`` of optimized LAWER.
    exploration : ndarray, shape (N,)
        ``u_exp`` (ones until :meth:`TemplateLawer.fit_policy`).
    values : ndarray, shape (N,)
        ``V^p(s_i)``.
    q_values : ndarray, shape (N,)
        The ``Q(s_i, w_i)`` of the advantages: ``Q^p(s_i, w_i)`` or ``Q~_i`` (``advantage_q``).
    kernel : sparse matrix, shape (N, N)
        State kernel ``w_ij^S`` of the data.
    trees : TreeKernel or None
        The tree kernel (``kernel="tree"``).
    residuals : ndarray, shape (N, k)
        ``(w_i - mu(s_i))^2`` (zeros until :meth:`TemplateLawer.fit_policy`).
    """

    states: FloatArray
    params: FloatArray
    targets: FloatArray
    regressed: FloatArray
    activations: FloatArray
    exploration: FloatArray
    values: FloatArray
    q_values: FloatArray
    kernel: sparse.csr_matrix
    trees: TreeKernel | None
    residuals: FloatArray


class TemplateLawer:
    """Optimized LAWER on one template's data (module docstring); a ``TemplateValueModel``.

    Parameters
    ----------
    lower, upper : array_like, shape (k,)
        The parameter box ``W_p``.
    settings : TemplateLawerSettings
        Kernels and optimization.
    mean_init, sigma_init : array_like, shape (k,), optional
        Initial parameter distribution (default: the box center and a quarter of its width).
    """

    def __init__(
        self,
        lower: ArrayLike,
        upper: ArrayLike,
        settings: TemplateLawerSettings,
        mean_init: ArrayLike | None = None,
        sigma_init: ArrayLike | None = None,
    ) -> None:
        self.lower, self.upper = check_bounds("template parameters", lower, upper)
        k = self.lower.shape[0]
        if len(settings.param_metric) != k:
            raise ConfigError(
                f"param_metric needs {k} entries (one per parameter), got {settings.param_metric}"
            )
        self.settings = settings
        center, width = (self.lower + self.upper) / 2.0, self.upper - self.lower
        self.mean_init = center if mean_init is None else check_array("mean_init", mean_init, (k,))
        self.sigma_init = width / 4.0 if sigma_init is None else check_array(
            "sigma_init", sigma_init, (k,))
        self.fitted: TemplateFit | None = None
        self._rng = np.random.default_rng(settings.seed)
        self._lwr_memo: tuple[TemplateFit, dict[str, LwrData]] | None = None

    # -- kernels ---------------------------------------------------------------------------
    def _state_kernel(self, trees: TreeKernel | None, a: FloatArray, b: FloatArray
                      ) -> sparse.csr_matrix:
        if trees is not None:
            return trees.matrix(a, b)
        return gaussian_kernel_matrix(a, b, self.settings.state_metric)

    def _fit_trees(self, states: FloatArray, values: FloatArray) -> TreeKernel:
        st = self.settings
        seed = int(self._rng.integers(2**31 - 1))
        return fit_tree_kernel(states, values, st.n_trees, st.k_split, st.n_min, seed,
                               st.tree_backend)

    def _lwr(self, f: TemplateFit, kind: str) -> LwrData:
        """The per-sample LWR terms of ``f`` for ``V^p`` (``"value"``) or ``mu`` (``"mean"``).

        Kept until the model is refitted: the greedy queries of a collection all reuse them.
        """
        if self._lwr_memo is None or self._lwr_memo[0] is not f:
            self._lwr_memo = (f, {})
        memo = self._lwr_memo[1]
        if kind not in memo:
            y = f.regressed[:, None] if kind == "value" else f.params
            memo[kind] = lwr_data(f.states, y, f.activations)
        return memo[kind]

    def _value_fit(self, w: sparse.csr_matrix, s: FloatArray, y: FloatArray, u: FloatArray,
                   queries: FloatArray, data: LwrData | None = None) -> FloatArray:
        """``V^p`` at ``queries`` by LWR on ``(s, y)`` weighted ``u`` (``data``: its terms)."""
        fit = kernel_lwr(w, s, y[:, None], queries, u) if data is None else lwr_at(
            data, w, queries)
        v = fit.value[:, 0]
        if self.settings.bound_value:
            v = np.minimum(v, local_max(w, y, BOUND_THRESHOLD))
        fallback = float(np.sum(u * y) / np.sum(u)) if np.sum(u) > 0 else float(np.mean(y))
        return np.asarray(np.where(fit.total > 0, v, fallback))

    # -- fitting ---------------------------------------------------------------------------
    def fit(self, states: FloatArray, actions: FloatArray, targets: FloatArray) -> None:
        """One FQI iteration on ``H^p``: steps 1-3 of the module docstring.

        Parameters
        ----------
        states : ndarray, shape (N, n)
            The template's states.
        actions : ndarray, shape (N, k)
            Its parameters (inside ``W_p``).
        targets : ndarray, shape (N,)
            ``Q~_i`` of eq. (7.4).

        Raises
        ------
        ShapeError, NonFiniteError
            Malformed data.
        BoundsError
            A parameter outside ``W_p``.
        """
        st = self.settings
        s = check_array("template states", states, (None, None))
        a = check_array("template parameters", actions, (s.shape[0], self.lower.shape[0]))
        y = check_array("targets", targets, (s.shape[0],))
        if s.shape[0] == 0:
            raise ConfigError("a template model needs at least one sample")
        if st.kernel == "gauss" and s.shape[1] != len(st.state_metric):
            raise ConfigError(
                f"state_metric has {len(st.state_metric)} entries, the states {s.shape[1]}"
            )
        outside = np.flatnonzero(np.any((a < self.lower) | (a > self.upper), axis=1))
        if outside.size:
            raise BoundsError(
                f"template parameters of sample {int(outside[0])} "
                f"({a[outside[0]].tolist()}) lie outside the box "
                f"[{self.lower.tolist()}, {self.upper.tolist()}]"
            )
        prev = self.fitted
        same = prev is not None and prev.states.shape == s.shape and np.array_equal(
            prev.states, s) and np.array_equal(prev.params, a)
        trees = None
        if st.kernel == "tree":
            trees = self._fit_trees(s, prev.values if same and prev is not None else y)
        w_s = prev.kernel if same and prev is not None and trees is None else (
            self._state_kernel(trees, s, s))
        q = self._q_at_data(w_s, s, a, y)
        y_v = q if st.value_targets == "fitted" else y
        q_adv = q if st.advantage_q == "fitted" else y
        run = _Refresher(self, s, y_v, q_adv, trees, w_s)
        if same and prev is not None and st.warm_start:
            u0 = prev.activations
        else:
            u0 = initial_activations(w_s, 1.0, st.start)
        u, problem = optimize_activations(u0, run.refresh, 1.0, st.lam, st.n_opt, st.m_opt,
                                          st.max_step, rule=st.step_rule)
        values = self._value_fit(problem.kernel, s, y_v, u, s)
        self.fitted = TemplateFit(s, a, y, y_v, u, np.ones_like(u), values, q_adv,
                                  problem.kernel, run.trees, np.zeros_like(a))

    def _q_at_data(self, w_s: sparse.csr_matrix, s: FloatArray, a: FloatArray, y: FloatArray
                   ) -> FloatArray:
        """``Q^p(s_i, w_i)`` by LWR on ``[s, w]`` with the kernel ``w^S w^W`` (step 1)."""
        coo = w_s.tocoo()
        d_w = np.asarray(self.settings.param_metric)
        diff = a[coo.row] - a[coo.col]
        w_q = sparse.csr_matrix(
            (coo.data * np.exp(-np.sum(d_w * diff**2, axis=1)), (coo.row, coo.col)),
            shape=w_s.shape,
        )
        x = np.hstack([s, a])
        return np.asarray(kernel_lwr(w_q, x, y[:, None], x).value[:, 0])

    def fit_policy(self) -> None:
        """``u_exp`` (``eta = eta_exp``, the last kernel and advantages) and eq. (4.17)'s fit.

        Raises
        ------
        ConfigError
            Before :meth:`fit`.
        """
        f = self._require()
        st = self.settings
        problem = make_problem(f.q_values, f.values, f.kernel)
        u_exp, _ = optimize_activations(
            initial_activations(f.kernel, st.eta_exp, st.start), lambda _u: problem,
            st.eta_exp, st.lam, st.n_opt, st.m_opt, st.max_step, rule=st.step_rule,
        )
        mu = self._mean_at(f, f.kernel, f.states)
        self.fitted = TemplateFit(
            f.states, f.params, f.targets, f.regressed, f.activations, u_exp, f.values,
            f.q_values,
            f.kernel, f.trees, (f.params - mu) ** 2,
        )

    def _require(self) -> TemplateFit:
        if self.fitted is None:
            raise ConfigError("the template model has no data: fit it first")
        return self.fitted

    # -- queries ---------------------------------------------------------------------------
    def _mean_at(self, f: TemplateFit, w: sparse.csr_matrix, states: FloatArray) -> FloatArray:
        fit = lwr_at(self._lwr(f, "mean"), w, states)
        mu = np.where(fit.total[:, None] > 0, fit.value, self.mean_init[None, :])
        return np.asarray(np.clip(mu, self.lower, self.upper))

    def _query_kernel(self, states: FloatArray) -> tuple[TemplateFit, FloatArray,
                                                          sparse.csr_matrix]:
        f = self._require()
        s = check_array("template states", states, (None, f.states.shape[1]))
        return f, s, self._state_kernel(f.trees, s, f.states)

    def greedy(self, states: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``V^p`` (M,) and the greedy parameters ``mu(s)`` (M, k) at states (M, n)."""
        f, s, w = self._query_kernel(states)
        v = self._value_fit(w, f.states, f.regressed, f.activations, s, self._lwr(f, "value"))
        if self.settings.unsupported == "worst":
            near = gaussian_kernel_matrix(s, f.states, self.settings.state_metric, BOUND_THRESHOLD)
            v = np.where(np.diff(near.indptr) == 0, float(f.targets.min()), v)
        return v, self._mean_at(f, w, s)

    def distribution(self, states: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Mean (M, k) and standard deviation (M, k) of ``pi_p(w | s)`` (the prior before data)."""
        if self.fitted is None:
            m = np.atleast_2d(np.asarray(states, dtype=np.float64)).shape[0]
            return (np.tile(self.mean_init, (m, 1)), np.tile(self.sigma_init, (m, 1)))
        f, s, w = self._query_kernel(states)
        var = kernel_mean(w, f.residuals, f.exploration, self.sigma_init**2, self.settings.alpha0)
        return self._mean_at(f, w, s), np.sqrt(var)

    def sample(self, states: FloatArray, rng: np.random.Generator) -> FloatArray:
        """Parameters ``w ~ pi_p(w | s)`` clipped to ``W_p``, shape (M, k)."""
        mean, std = self.distribution(states)
        return np.asarray(np.clip(mean + std * rng.standard_normal(mean.shape),
                                  self.lower, self.upper))


class _Refresher:
    """The ``refresh`` of one fit: ``V^p`` with the current ``u``, the tree kernel refitted."""

    def __init__(self, model: TemplateLawer, states: FloatArray, targets: FloatArray,
                 q_values: FloatArray, trees: TreeKernel | None, kernel: sparse.csr_matrix
                 ) -> None:
        self.model, self.states, self.targets, self.q_values = model, states, targets, q_values
        self.trees, self.kernel = trees, kernel
        self.calls = 0

    def refresh(self, u: FloatArray) -> ActivationProblem:
        """Advantages ``Q - V`` and kernel for the current activations ``u``."""
        s, y = self.states, self.targets
        v = self.model._value_fit(self.kernel, s, y, u, s)
        if self.trees is not None and self.calls > 0:
            self.trees = self.model._fit_trees(s, v)
            self.kernel = self.trees.matrix(s, s)
            v = self.model._value_fit(self.kernel, s, y, u, s)
        self.calls += 1
        return make_problem(self.q_values, v, self.kernel)
