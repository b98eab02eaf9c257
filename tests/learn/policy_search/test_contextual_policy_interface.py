"""The linear-Gaussian contextual policy (eq. (10.20)) and the contextual ask/tell base.

Truths: ``log N(w | A [1; s], Sigma)`` against :func:`scipy.stats.multivariate_normal.logpdf`
(1e-12), the mean and ``phi(s) = [1; s]`` written by hand (exact), the samples' moments at a
stated statistical bound (seed 5), the history window by hand, every message in full.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from exact_message import full
from scipy.stats import multivariate_normal

from ocskills.core.exceptions import BoundsError, ConfigError, ShapeError, SolverError
from ocskills.learn.policy_search.contextual.interface import (
    CallableContextualEvaluator,
    ContextualPolicySearch,
    check_search_options,
    unit_contexts,
)
from ocskills.learn.policy_search.contextual.policy import LinearGaussianPolicy, context_features
from ocskills.learn.policy_search.search_space import BoxSpace

GAIN = np.array([[0.5, 1.0, -2.0], [-1.0, 0.25, 3.0]])  # dim 2, context_dim 2
COV = np.array([[2.0, 0.6], [0.6, 0.5]])


# -- context_features and the policy --------------------------------------------------------
def test_context_features_are_one_then_the_context() -> None:
    s = np.array([[2.0, -3.0], [0.5, 7.0], [0.0, 0.0]])
    np.testing.assert_array_equal(context_features(s, 2), [[1, 2, -3], [1, 0.5, 7], [1, 0, 0]])
    np.testing.assert_array_equal(context_features([[4.0]], 1), [[1.0, 4.0]])


@pytest.mark.parametrize(("contexts", "shape"), [(np.zeros((0, 2)), (0, 2)),
                                                 (np.zeros((3, 1)), (3, 1))])
def test_context_features_refuse_empty_or_wrong_width(contexts: Any, shape: tuple) -> None:
    message = f"contexts must have shape (any, 2), got shape {shape}"
    with pytest.raises(ShapeError, match=full(message)):
        context_features(contexts, 2)


def test_policy_mean_offset_and_gain_by_hand() -> None:
    pol = LinearGaussianPolicy(GAIN.tolist(), COV.tolist())  # lists become float arrays
    assert isinstance(pol.gain, np.ndarray) and isinstance(pol.covariance, np.ndarray)
    assert (pol.dim, pol.context_dim) == (2, 2)
    s = np.array([[1.0, 2.0], [-1.0, 0.5]])
    by_hand = [[0.5 + 1.0 - 4.0, -1.0 + 0.25 + 6.0], [0.5 - 1.0 - 1.0, -1.0 - 0.25 + 1.5]]
    np.testing.assert_allclose(pol.mean(s), by_hand, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(pol.offset, [0.5, -1.0])
    np.testing.assert_array_equal(pol.context_gain, [[1.0, -2.0], [0.25, 3.0]])
    pol.offset[0] = 99.0  # copies: the policy is unchanged
    pol.context_gain[0, 0] = 99.0
    np.testing.assert_array_equal(pol.gain, GAIN)


def test_policy_without_context_variables_is_its_offset() -> None:
    pol = LinearGaussianPolicy(np.array([[2.0], [3.0]]), np.eye(2))
    assert pol.context_dim == 0
    np.testing.assert_array_equal(pol.mean(np.zeros((3, 0))), [[2.0, 3.0]] * 3)


def test_policy_log_density_is_scipys_gaussian() -> None:
    rng = np.random.default_rng(3)
    pol = LinearGaussianPolicy(GAIN, COV)
    s = rng.normal(size=(6, 2))
    w = rng.normal(size=(6, 2)) * 3.0
    mu = s @ GAIN[:, 1:].T + GAIN[:, 0]
    ref = [multivariate_normal.logpdf(w[i], mu[i], COV) for i in range(6)]
    out = pol.log_density(s, w)
    assert out.shape == (6,)
    np.testing.assert_allclose(out, ref, rtol=0, atol=1e-12)
    # one dimension, one context: log N(w | b + m s, v) in closed form
    one = LinearGaussianPolicy(np.array([[1.0, 2.0]]), np.array([[4.0]]))
    expect = -0.5 * ((5.0 - 7.0) ** 2 / 4.0 + np.log(4.0) + np.log(2 * np.pi))
    np.testing.assert_allclose(one.log_density([[3.0]], [[5.0]]), [expect], rtol=0, atol=1e-14)


def test_policy_log_density_messages() -> None:
    pol = LinearGaussianPolicy(GAIN, COV)
    with pytest.raises(ShapeError, match=full("params must have shape (1, 2), got shape (1, 3)")):
        pol.log_density([[0.0, 0.0]], [[0.0, 0.0, 0.0]])
    singular = LinearGaussianPolicy(GAIN, np.diag([1.0, 0.0]))
    message = "log_density needs a positive definite covariance"
    with pytest.raises(BoundsError, match=full(message)):
        singular.log_density([[0.0, 0.0]], [[0.0, 0.0]])


def test_policy_samples_have_the_policys_moments() -> None:
    """20 000 draws per context, seed 5: mean within 5 standard errors, covariance within 5 %."""
    pol = LinearGaussianPolicy(GAIN, COV)
    n = 20000
    s = np.repeat([[1.0, 2.0], [-1.0, 0.5]], n, axis=0)
    w = pol.sample(s, np.random.default_rng(5))
    assert w.shape == (2 * n, 2)
    for k in range(2):
        rows = w[k * n:(k + 1) * n]
        se = np.sqrt(np.diag(COV) / n)
        assert np.all(np.abs(rows.mean(axis=0) - pol.mean(s[k * n:k * n + 1])[0]) < 5 * se)
        np.testing.assert_allclose(np.cov(rows.T), COV, rtol=0, atol=0.05 * COV.max())
    # a zero covariance draws the mean exactly; a rank-one one stays on its line
    fixed = LinearGaussianPolicy(GAIN, np.zeros((2, 2)))
    np.testing.assert_array_equal(fixed.sample(s[:3], np.random.default_rng(1)), fixed.mean(s[:3]))
    line = LinearGaussianPolicy(GAIN, np.array([[1.0, 2.0], [2.0, 4.0]]))
    d = line.sample(s[:50], np.random.default_rng(2)) - line.mean(s[:50])
    np.testing.assert_allclose(2.0 * d[:, 0] - d[:, 1], 0.0, atol=1e-12)
    assert np.std(d[:, 0]) > 0.5


@pytest.mark.parametrize(("gain", "cov", "message"), [
    (np.zeros(3), np.eye(3), "gain must have shape (any, any), got shape (3,)"),
    (np.zeros((3, 0)), np.eye(3), "gain must have shape (any, any), got shape (3, 0)"),
    (np.zeros((3, 2)), np.eye(2), "covariance must have shape (3, 3), got shape (2, 2)"),
])
def test_policy_shape_messages(gain: Any, cov: Any, message: str) -> None:
    with pytest.raises(ShapeError, match=full(message)):
        LinearGaussianPolicy(gain, cov)


def test_policy_symmetry_and_definiteness_tolerances() -> None:
    """Asymmetry up to 1e-12 max(1, max|Sigma|), eigenvalues down to -1e-10 of it are accepted."""
    g = np.zeros((2, 2))
    LinearGaussianPolicy(g, np.array([[1.0, 0.0], [0.5e-12, 1.0]]))
    with pytest.raises(BoundsError, match=full("covariance must be symmetric")):
        LinearGaussianPolicy(g, np.array([[1.0, 0.0], [2e-12, 1.0]]))
    big = np.diag([1e6, 1.0])
    LinearGaussianPolicy(g, big + [[0.0, 0.0], [0.5e-6, 0.0]])  # scale 1e6: 5e-7 < 1e-6
    with pytest.raises(BoundsError, match=full("covariance must be symmetric")):
        LinearGaussianPolicy(g, big + [[0.0, 0.0], [2e-6, 0.0]])
    small = np.diag([1e-3, 1e-3])  # scale stays 1 below 1
    LinearGaussianPolicy(g, small + [[0.0, 0.0], [0.5e-12, 0.0]])
    with pytest.raises(BoundsError, match=full("covariance must be symmetric")):
        LinearGaussianPolicy(g, small + [[0.0, 0.0], [1.5e-12, 0.0]])
    with pytest.raises(BoundsError, match=full("covariance must be symmetric")):
        LinearGaussianPolicy(g, np.array([[2.0, 1.0 + 1e-9], [1.0, 2.0]]))  # no relative slack
    LinearGaussianPolicy(g, np.diag([1.0, -1e-10]))  # exactly at the bound: accepted
    pol = LinearGaussianPolicy(g, np.diag([1.0, -0.5e-10]))
    np.testing.assert_array_equal(pol.sample(np.zeros((4, 1)), np.random.default_rng(0))[:, 1], 0.0)
    with pytest.raises(BoundsError, match=full(
            "covariance must be positive semi-definite, smallest eigenvalue -2e-10")):
        LinearGaussianPolicy(g, np.diag([1.0, -2e-10]))
    LinearGaussianPolicy(g, np.diag([1e6, -0.5e-4]))  # -1e-10 * 1e6 = -1e-4
    with pytest.raises(BoundsError, match=full(
            "covariance must be positive semi-definite, smallest eigenvalue -0.0002")):
        LinearGaussianPolicy(g, np.diag([1e6, -2e-4]))


# -- the shared options, unit contexts, the evaluator ---------------------------------------
@pytest.mark.parametrize(("args", "message"), [
    ((2, 0, None, None), "popsize must be a positive integer, got 0"),
    ((2, True, None, None), "popsize must be a positive integer, got True"),
    ((2, 2.5, None, None), "popsize must be a positive integer, got 2.5"),
    ((2, 3, 0, None), "n_history must be a positive integer or None, got 0"),
    ((2, 3, None, BoxSpace([0.0], [1.0])), "context_space must be a BoxSpace of dimension 2"),
    ((2, 3, None, "box"), "context_space must be a BoxSpace of dimension 2"),
])
def test_check_search_options_messages(args: tuple, message: str) -> None:
    with pytest.raises(ConfigError, match=full(message)):
        check_search_options(*args)


def test_check_search_options_accepts_the_bounds() -> None:
    check_search_options(2, 1, 1, BoxSpace([0.0, 0.0], [1.0, 1.0]))
    check_search_options(1, 3.0, None, None)  # type: ignore[arg-type]


def test_unit_contexts_by_hand() -> None:
    s = np.array([[1.0, 10.0], [3.0, 20.0]])
    assert unit_contexts(s, None) is s
    box = BoxSpace([1.0, 0.0], [5.0, 40.0])
    np.testing.assert_allclose(unit_contexts(s, box), [[0.0, 0.25], [0.5, 0.5]], atol=1e-15)


def test_callable_contextual_evaluator_counts_rows_and_checks_shape() -> None:
    ev = CallableContextualEvaluator(lambda s, w: (s[:, 0] + w.sum(axis=1)).astype(int)[:, None])
    out = ev.context_costs(np.array([[1.0], [2.0]]), np.array([[0.5, 0.6], [1.0, 1.0]]))
    assert out.dtype == np.float64 and out.shape == (2,)
    np.testing.assert_array_equal(out, [2.0, 4.0])
    assert ev.episodes == 2
    ev.context_costs(np.zeros((3, 1)), np.zeros((3, 2)))
    assert ev.episodes == 5
    bad = CallableContextualEvaluator(lambda s, w: np.zeros(4))
    message = "contextual costs must have shape (3,), got shape (4,)"
    with pytest.raises(ShapeError, match=full(message)):
        bad.context_costs(np.zeros((3, 1)), np.zeros((3, 2)))
    assert bad.episodes == 0


# -- the ask/tell base ----------------------------------------------------------------------
class _Fixed(ContextualPolicySearch):
    """Proposes ``out(contexts)``; its policy is the box center with a context gain of 1."""

    def __init__(self, space: BoxSpace, out: Any = None, **kw: Any) -> None:
        super().__init__(space, 1, **kw)
        self.out = out
        self.told: list[tuple] = []

    @property
    def popsize(self) -> int:
        return 2

    def _ask(self, contexts: np.ndarray) -> Any:
        return self.out(contexts)

    def _tell(self, contexts: np.ndarray, params: np.ndarray, costs: np.ndarray) -> None:
        self.told.append((contexts, params, costs, self.history))

    def _policy(self) -> LinearGaussianPolicy:
        return LinearGaussianPolicy(np.array([[0.5, 1.0], [0.5, -1.0]]), np.eye(2))

    def _get_state(self) -> dict[str, Any]:
        return {}

    def _set_state(self, state: dict[str, Any]) -> None:
        pass


BOX = BoxSpace([0.0, 0.0], [1.0, 1.0])


@pytest.mark.parametrize(("kw", "message"), [
    ({"context_dim": 0}, "context_dim must be a positive integer, got 0"),
    ({"context_dim": True}, "context_dim must be a positive integer, got True"),
    ({"context_dim": 1.5}, "context_dim must be a positive integer, got 1.5"),
    ({"history_size": -1}, "history_size must be a non-negative integer or None, got -1"),
    ({"history_size": True}, "history_size must be a non-negative integer or None, got True"),
    ({"history_size": 2.5}, "history_size must be a non-negative integer or None, got 2.5"),
])
def test_contextual_search_option_messages(kw: dict, message: str) -> None:
    class Bare(_Fixed):
        def __init__(self, **k: Any) -> None:
            ContextualPolicySearch.__init__(self, BOX, k.pop("context_dim", 1), **k)

    with pytest.raises(ConfigError, match=full(message)):
        Bare(**kw)


def test_contextual_search_defaults_and_empty_history() -> None:
    search = _Fixed(BOX)
    assert search.history_size == 0 and search.context_dim == 1
    h = search.history
    assert h.contexts.shape == (0, 1) and h.params.shape == (0, 2) and h.costs.shape == (0,)
    assert isinstance(_Fixed(BOX, history_size=3.0).history_size, int)


def test_contextual_mean_is_the_policy_mean_clipped() -> None:
    search = _Fixed(BOX)
    np.testing.assert_allclose(search.mean([[0.25], [2.0]]), [[0.75, 0.25], [1.0, 0.0]], atol=1e-15)
    shape_message = "contexts must have shape (any, 1), got shape {}"
    with pytest.raises(ShapeError, match=full(shape_message.format((0, 1)))):
        search.mean(np.zeros((0, 1)))
    with pytest.raises(ShapeError, match=full(shape_message.format((2, 2)))):
        search.ask(np.zeros((2, 2)))
    empty = _Fixed(BOX, lambda s: np.zeros((0, 2)))  # no context: refused before _ask
    with pytest.raises(ShapeError, match=full(shape_message.format((0, 1)))):
        empty.ask(np.zeros((0, 1)))
    with pytest.raises(ShapeError, match=full(shape_message.format((0, 1)))):
        empty.tell(np.zeros((0, 1)), np.zeros((0, 2)), np.zeros(0))
    assert empty.iteration == 0 and not empty.told


@pytest.mark.parametrize(("out", "message"), [
    (lambda s: np.full((len(s) + 1, 2), 0.5), "_Fixed produced invalid parameters of shape (3, 2)"),
    (lambda s: np.full((len(s), 3), 0.5), "_Fixed produced invalid parameters of shape (2, 3)"),
    (lambda s: np.full((len(s), 2), np.nan), "_Fixed produced invalid parameters of shape (2, 2)"),
    (lambda s: np.full((len(s), 2), 1.5), "_Fixed produced parameters outside the bounds"),
])
def test_contextual_ask_refuses_what_the_search_produced(out: Any, message: str) -> None:
    with pytest.raises(SolverError, match=full(message)):
        _Fixed(BOX, out).ask(np.zeros((2, 1)))


def test_contextual_ask_returns_float_params_inside_the_box() -> None:
    params = _Fixed(BOX, lambda s: [[0, 1]] * len(s)).ask([[0.0], [1.0]])
    assert params.dtype == np.float64
    np.testing.assert_array_equal(params, [[0.0, 1.0], [0.0, 1.0]])


def test_contextual_tell_checks_and_counts() -> None:
    search = _Fixed(BOX)
    with pytest.raises(ShapeError, match=full("params must have shape (2, 2), got shape (3, 2)")):
        search.tell(np.zeros((2, 1)), np.zeros((3, 2)), np.zeros(2))
    with pytest.raises(ShapeError, match=full("costs must have shape (2,), got shape (3,)")):
        search.tell(np.zeros((2, 1)), np.zeros((2, 2)), np.zeros(3))
    with pytest.raises(BoundsError, match=full("params[0][0] = 2 lies outside its range [0, 1]")):
        search.tell(np.zeros((2, 1)), [[2.0, 0.0], [0.0, 0.0]], np.zeros(2))
    assert search.iteration == 0 and search.n_candidates == 0 and not search.told
    search.tell([[1.0], [2.0]], [[0.1, 0.2], [0.3, 0.4]], [5, 6])
    assert search.iteration == 1 and search.n_candidates == 2
    s, w, c, h = search.told[0]
    np.testing.assert_array_equal(s, [[1.0], [2.0]])
    np.testing.assert_array_equal(c, [5.0, 6.0])
    np.testing.assert_array_equal(h.contexts, [[1.0], [2.0]])  # history holds them at _tell
    np.testing.assert_array_equal(h.params, w)


def _tell_three(search: _Fixed) -> None:
    for k in range(3):  # batches of 2, contexts 2k, 2k + 1
        s = np.array([[2.0 * k], [2.0 * k + 1]])
        search.tell(s, np.full((2, 2), 0.1 * (k + 1)), s[:, 0] + 10)


@pytest.mark.parametrize(("size", "kept"), [(0, [4, 5]), (None, [0, 1, 2, 3, 4, 5]),
                                            (3, [3, 4, 5]), (1, [5]), (10, [0, 1, 2, 3, 4, 5])])
def test_contextual_history_window(size: int | None, kept: list[int]) -> None:
    search = _Fixed(BOX, history_size=size)
    _tell_three(search)
    h = search.history
    np.testing.assert_array_equal(h.contexts[:, 0], kept)
    np.testing.assert_array_equal(h.costs, np.array(kept) + 10.0)
    np.testing.assert_allclose(h.params[:, 0], [0.1 * (k // 2 + 1) for k in kept], atol=1e-15)
    h.contexts[:] = -1.0  # a copy
    assert search.history.contexts[0, 0] == kept[0]


def test_contextual_state_round_trip_restores_the_history() -> None:
    search = _Fixed(BOX, history_size=None)
    _tell_three(search)
    state = search.state_dict()
    restored = _Fixed(BOX, history_size=None)
    restored.load_state_dict(state)
    for a, b in zip(restored.history, search.history, strict=True):
        np.testing.assert_array_equal(a, b)
        assert a.dtype == np.float64
    assert restored.iteration == 3 and restored.n_candidates == 6
    search.tell([[7.0]], [[0.9, 0.9]], [1.0])  # the snapshot does not share the arrays
    assert restored.history.contexts.shape == (6, 1)
    assert state["books"]["history"][0].shape == (6, 1)
