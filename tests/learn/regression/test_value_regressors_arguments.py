"""The ch. 4 regressors' arithmetic and arguments against closed forms (mutation-testing survivors).

Truths used: per-key weighted means counted by hand (tables), ``numpy.linalg.lstsq`` on the
augmented inputs ``[1, z]`` (the global affine fit), scikit-learn's own ``ExtraTreesRegressor``
and ``MLPRegressor`` with the same settings and seeds (the wrappers), the closed forms of the
kernel helpers (ch. 4.4: ``exp(-dz^T D dz) = exp(-1/2 |dz / h|^2)`` for ``h = 1 / sqrt(2 D)``)
and every error message in full.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from exact_message import full
from sklearn.ensemble import ExtraTreesRegressor
from sklearn.neural_network import MLPRegressor

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.learn.regression import (
    ExtraTreesRegression,
    LwrRegression,
    MlpRegression,
    Predictor,
    Regressor,
    TabularRegressor,
)
from ocskills.learn.regression.extra_trees import SklearnPredictor, check_training_data
from ocskills.learn.regression.kernels import (
    check_bandwidth,
    cutoff_radius,
    kernel_weights,
    metric_bandwidth,
    suggest_bandwidth,
)
from ocskills.learn.regression.linear_model import LinearModel, global_linear_fit
from ocskills.learn.regression.lwr import (
    DEFAULT_RIDGE,
    DEFAULT_WEIGHT_CUTOFF,
    build_index,
    lwr_predict,
)
from ocskills.learn.regression.lwr_regression import LwrFunction

# -- TabularRegressor / TablePredictor ------------------------------------------------------

def test_tabular_fit_is_the_weighted_mean_per_distinct_row() -> None:
    """2-D keys (whose entries repeat across rows, so only row-wise uniqueness is right), weights
    summing to 0.5 on one key and 0 on another (-> ``default``), more columns (3) than keys."""
    z = np.array([[0.0, 1.0, 2.0], [1.0, 0.0, 2.0], [0.0, 1.0, 2.0], [2.0, 2.0, 2.0]])
    y = np.array([1.0, 4.0, 3.0, 8.0])
    u = np.array([0.125, 0.25, 0.375, 0.0])  # key (0, 1, 2): 0.5 in all
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no 0 / 0 on the zero-weight key
        f = TabularRegressor(default=-1.5).fit(z, y, u)
    # keys sorted lexicographically; values: (0.125 * 1 + 0.375 * 3) / 0.5 = 2.5, 4, default
    np.testing.assert_array_equal(f.keys, [[0.0, 1.0, 2.0], [1.0, 0.0, 2.0], [2.0, 2.0, 2.0]])
    assert f.values.dtype == np.float64 and f.values.shape == (3,)
    np.testing.assert_allclose(f.values, [2.5, 4.0, -1.5], rtol=1e-15, atol=0)
    assert f.default == -1.5
    q = np.array([[1.0, 0.0, 2.0], [0.0, 0.0, 2.0], [0.0, 1.0, 2.0], [2.0, 2.0, 2.0]])
    np.testing.assert_allclose(f.predict(q), [4.0, -1.5, 2.5, -1.5], rtol=1e-15, atol=0)
    # without weights: the plain mean (0 + 1 + 3) / 2 per key; a single sample is a table too
    plain = TabularRegressor().fit(z, y)
    np.testing.assert_allclose(plain.values, [2.0, 4.0, 8.0], rtol=1e-15, atol=0)
    one = TabularRegressor().fit(z[:1], y[:1])
    np.testing.assert_array_equal(one.predict(z[:2]), [1.0, 0.0])


def test_tabular_errors_name_the_argument() -> None:
    z, y = np.zeros((3, 2)), np.zeros(3)
    reg = TabularRegressor()
    with pytest.raises(ConfigError, match=full("TabularRegressor needs at least one sample")):
        reg.fit(np.zeros((0, 2)), np.zeros(0))
    with pytest.raises(ShapeError, match=full("inputs must have shape (any, any), got shape (3,)")):
        reg.fit(np.zeros(3), y)
    with pytest.raises(ShapeError, match=full("targets must have shape (3,), got shape (2,)")):
        reg.fit(z, np.zeros(2))
    with pytest.raises(ShapeError,
                       match=full("sample_weight must have shape (3,), got shape (2,)")):
        reg.fit(z, y, np.ones(2))
    with pytest.raises(ConfigError, match=full(
            "TabularRegressor's sample_weight must be >= 0, got -1.0 at index 1")):
        reg.fit(z, y, np.array([1.0, -1.0, 2.0]))
    with pytest.raises(ShapeError, match=full("inputs must have shape (any, 2), got shape (1, 3)")):
        reg.fit(z, y).predict(np.zeros((1, 3)))


# -- LwrRegression ----------------------------------------------------------------------------

def _lwr_data() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(11)
    z = rng.uniform(-1.0, 1.0, (60, 2))
    y = np.sin(3.0 * z[:, 0]) * z[:, 1] + z[:, 0] ** 2
    return z, y, rng.uniform(0.5, 2.0, 60)


def test_lwr_regression_is_lwr_predict_with_its_settings() -> None:
    """Seed 11: the wrapper equals the direct call bit for bit, with settings that change it."""
    z, y, u = _lwr_data()
    q = np.array([[0.1, -0.2], [0.7, 0.4], [-0.9, 0.9]])
    D = [2.0, 0.5]
    reg = LwrRegression(D, neighbours=20, ridge=0.3, weight_cutoff=0.6)
    np.testing.assert_allclose(reg.bandwidth, [0.5, 1.0], rtol=1e-15)
    f = reg.fit(z, list(y), u)  # type: ignore[arg-type]  # a list: converted
    direct = lwr_predict(build_index(z, y[:, None], reg.bandwidth, u), q, k=20,
                         weight_cutoff=0.6, ridge=0.3).value[:, 0]
    np.testing.assert_array_equal(f.predict(q), direct)
    index = build_index(z, y[:, None], reg.bandwidth, u)
    default = lwr_predict(index, q).value[:, 0]
    # each setting matters on these data: leaving out one changes the prediction
    for partial in ({"weight_cutoff": 0.6, "ridge": 0.3}, {"k": 20, "ridge": 0.3},
                    {"k": 20, "weight_cutoff": 0.6}):
        other = lwr_predict(index, q, **partial).value[:, 0]  # type: ignore[arg-type]
        assert np.max(np.abs(other - direct)) > 1e-3  # 4e-3 to 0.13
    g = LwrRegression(D).fit(z, y, u)
    assert (g.neighbours, g.ridge, g.weight_cutoff) == (None, DEFAULT_RIDGE, DEFAULT_WEIGHT_CUTOFF)
    np.testing.assert_array_equal(g.predict(q), default)
    # the fitted function's own defaults are the LWR defaults
    h = LwrFunction(g.index)
    assert (h.neighbours, h.ridge, h.weight_cutoff) == (None, DEFAULT_RIDGE, DEFAULT_WEIGHT_CUTOFF)
    assert f.predict(np.zeros((0, 2))).shape == (0,)
    assert f.predict(q[:1]).shape == (1,)


# -- SklearnPredictor, check_training_data ----------------------------------------------------

class SumModel:
    """A 'fitted estimator' whose prediction is the row sum of what it is given."""

    def predict(self, X: np.ndarray) -> np.ndarray:
        return X.sum(axis=1)


class Float32Model:
    """A 'fitted estimator' answering in single precision (as some scikit-learn models do)."""

    def predict(self, X: np.ndarray) -> np.ndarray:
        return X.sum(axis=1).astype(np.float32)


def test_sklearn_predictor_undoes_the_standardization() -> None:
    """``y = m_y + s_y * model((z - m) / s)`` in closed form; no queries give (0,)."""
    p = SklearnPredictor(SumModel(), np.array([1.0, -2.0]), np.array([2.0, 4.0]), 3.0, 0.5)
    z = np.array([[3.0, 2.0], [1.0, -2.0]])
    # row 0: (3 - 1) / 2 + (2 + 2) / 4 = 2 -> 3 + 0.5 * 2 = 4; row 1: 0 -> 3
    np.testing.assert_array_equal(p.predict(z), [4.0, 3.0])
    np.testing.assert_array_equal(p.predict(z[:1]), [4.0])
    assert p.predict(np.zeros((0, 2))).shape == (0,)
    single = SklearnPredictor(Float32Model(), np.zeros(2), np.ones(2), 0.0, 1.0 / 3.0)
    out = single.predict(z)
    assert out.dtype == np.float64  # the model's float32 output is promoted before scaling
    np.testing.assert_array_equal(out, (1.0 / 3.0) * np.array([5.0, -1.0]))
    bare = SklearnPredictor(SumModel(), np.zeros(2), np.ones(2))
    np.testing.assert_array_equal(bare.predict(z), [5.0, -1.0])
    with pytest.raises(ShapeError, match=full("inputs must have shape (any, 2), got shape (1, 3)")):
        p.predict(np.zeros((1, 3)))


def test_check_training_data_messages_and_boundaries() -> None:
    z, y = np.zeros((3, 2)), np.zeros(3)
    assert check_training_data(z, y, None)[2] is None
    u = check_training_data(z, y, np.array([0.0, 0.0, 1e-300]))[2]
    np.testing.assert_array_equal(u, [0.0, 0.0, 1e-300])
    msg = full("sample_weight must be >= 0 with a positive sum")
    for bad in ([0.0, 0.0, 0.0], [1.0, -1e-300, 1.0], [1.0, -0.5, 0.0]):
        with pytest.raises(ConfigError, match=msg):
            check_training_data(z, y, np.array(bad))
    with pytest.raises(ConfigError, match=full("regression needs at least one sample")):
        check_training_data(np.zeros((0, 2)), np.zeros(0), None)
    with pytest.raises(ShapeError, match=full("inputs must have shape (any, any), got shape (3,)")):
        check_training_data(np.zeros(3), y, None)
    with pytest.raises(ShapeError, match=full("targets must have shape (3,), got shape (2,)")):
        check_training_data(z, np.zeros(2), None)
    with pytest.raises(ShapeError,
                       match=full("sample_weight must have shape (3,), got shape (2,)")):
        check_training_data(z, y, np.ones(2))


# -- ExtraTreesRegression -----------------------------------------------------------------------

def _tree_data() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(12)
    z = rng.uniform(-1.0, 1.0, (40, 3))
    return z, z[:, 0] - 2.0 * z[:, 1] * z[:, 2], rng.uniform(0.1, 1.0, 40)


def test_extra_trees_equal_scikit_learns_with_the_same_settings() -> None:
    """Seed 12: M = 3, K = 2, n_min = 5, seed 7, weights: the same predictions as
    scikit-learn's own estimator (no standardization: trees are scale invariant)."""
    z, y, u = _tree_data()
    q = np.random.default_rng(13).uniform(-1.0, 1.0, (15, 3))
    f = ExtraTreesRegression(n_trees=3, max_features=2, min_samples_split=5, seed=7).fit(z, y, u)
    ref = ExtraTreesRegressor(n_estimators=3, max_features=2, min_samples_split=5,
                              random_state=7).fit(z, y, sample_weight=u)
    np.testing.assert_array_equal(f.predict(q), ref.predict(q))
    assert f.predict(np.zeros((0, 3))).shape == (0,)  # scikit-learn itself refuses 0 rows
    np.testing.assert_array_equal(f.input_mean, np.zeros(3))
    np.testing.assert_array_equal(f.input_scale, np.ones(3))
    assert (f.target_mean, f.target_scale) == (0.0, 1.0)
    assert f.model.n_jobs == 1  # type: ignore[attr-defined]
    other = ExtraTreesRegression(n_trees=3, max_features=2, min_samples_split=5, seed=8)
    assert np.max(np.abs(other.fit(z, y, u).predict(q) - ref.predict(q))) > 1e-3
    unweighted = ExtraTreesRegressor(n_estimators=3, max_features=2, min_samples_split=5,
                                     random_state=7).fit(z, y)
    assert np.max(np.abs(unweighted.predict(q) - ref.predict(q))) > 1e-3  # weights matter


def test_extra_trees_defaults_are_ce_tree_settings() -> None:
    """ch. 4.5: M = 20, K = all inputs, n_min = 2, seed 0, one job (the explicit call)."""
    reg = ExtraTreesRegression()
    assert (reg.n_trees, reg.max_features, reg.min_samples_split, reg.seed, reg.n_jobs) == (
        20, None, 2, 0, 1)
    z, y, _ = _tree_data()
    q = z[:5] + 0.05
    ref = ExtraTreesRegressor(n_estimators=20, max_features=3, min_samples_split=2,
                              random_state=0, n_jobs=1).fit(z, y)
    np.testing.assert_array_equal(reg.fit(z, y).predict(q), ref.predict(q))


def test_extra_trees_boundaries_and_messages() -> None:
    z, y, _ = _tree_data()
    for ok in (ExtraTreesRegression(n_trees=1), ExtraTreesRegression(min_samples_split=2),
               ExtraTreesRegression(max_features=1), ExtraTreesRegression(max_features=3)):
        assert ok.fit(z, y).predict(z[:2]).shape == (2,)
    msg = full("extra-trees need n_trees >= 1 and min_samples_split >= 2")
    for bad in (ExtraTreesRegression(n_trees=0), ExtraTreesRegression(min_samples_split=1)):
        with pytest.raises(ConfigError, match=msg):
            bad.fit(z, y)
    for k in (0, 4):
        with pytest.raises(ConfigError, match=full(f"max_features K must lie in [1, 3], got {k}")):
            ExtraTreesRegression(max_features=k).fit(z, y)
    with pytest.raises(ConfigError, match=full("sample_weight must be >= 0 with a positive sum")):
        ExtraTreesRegression().fit(z, y, np.zeros(40))


# -- MlpRegression ------------------------------------------------------------------------------

def test_mlp_is_scikit_learns_on_standardized_data() -> None:
    """Seed 14: inputs with a constant column (scale 1 there) and weights; the wrapper equals
    scikit-learn's ``MLPRegressor`` (tanh, L-BFGS) fitted on ``(z - m) / s``, ``(y - m_y) / s_y``
    and mapped back, to round-off (1e-12: the same floating-point operations)."""
    rng = np.random.default_rng(14)
    z = np.column_stack([rng.uniform(-3.0, 5.0, 30), np.full(30, 2.0), rng.uniform(0.0, 1.0, 30)])
    y = 10.0 + 0.3 * np.sin(z[:, 0]) + z[:, 2]  # target std below 1, as is column 2's
    u = rng.uniform(0.2, 1.0, 30)
    reg = MlpRegression(hidden=(4, 3), max_iter=20, seed=5)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the iteration budget is not reported as a failure
        f = reg.fit(z, y, u)
    m, s = z.mean(axis=0), np.array([z[:, 0].std(), 1.0, z[:, 2].std()])
    assert s[2] < 1.0 and y.std() < 1.0
    ref = MLPRegressor(hidden_layer_sizes=(4, 3), activation="tanh", solver="lbfgs", max_iter=20,
                       random_state=5)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref.fit((z - m) / s, (y - y.mean()) / y.std(), sample_weight=u)
    np.testing.assert_allclose(f.input_mean, m, rtol=1e-15)
    np.testing.assert_allclose(f.input_scale, s, rtol=1e-15)
    assert (f.target_mean, f.target_scale) == (pytest.approx(y.mean(), rel=1e-15),
                                                pytest.approx(y.std(), rel=1e-15))
    q = np.column_stack([np.linspace(-3.0, 5.0, 7), np.full(7, 2.0), np.linspace(0.0, 1.0, 7)])
    expected = y.mean() + y.std() * ref.predict((q - m) / s)
    np.testing.assert_allclose(f.predict(q), expected, rtol=1e-12, atol=0)
    # constant targets: scale 1, the prediction is the constant
    c = MlpRegression(hidden=(2,), max_iter=5).fit(z, np.full(30, 3.0))
    assert c.target_scale == 1.0 and c.target_mean == 3.0


def test_mlp_defaults_and_messages() -> None:
    """ch. 4.5's CE-Net: 2 x 10 tanh units, 600 iterations, seed 0 (the explicit setting)."""
    reg = MlpRegression()
    assert (reg.hidden, reg.max_iter, reg.seed) == ((10, 10), 600, 0)
    z = np.linspace(-1.0, 1.0, 12)[:, None]
    model = MlpRegression(hidden=(3,), max_iter=3, seed=2).fit(z, z[:, 0] ** 2).model
    assert isinstance(model, MLPRegressor)
    assert (model.hidden_layer_sizes, model.activation, model.solver, model.max_iter,
            model.random_state) == ((3,), "tanh", "lbfgs", 3, 2)
    a = MlpRegression(max_iter=40).fit(z, z[:, 0] ** 2).predict(z)
    b = MlpRegression(hidden=(10, 10), max_iter=40, seed=0).fit(z, z[:, 0] ** 2).predict(z)
    np.testing.assert_array_equal(a, b)
    assert MlpRegression(hidden=(1,), max_iter=1).fit(z, z[:, 0]).predict(z).shape == (12,)
    msg = full("MLP needs max_iter >= 1 and at least one non-empty hidden layer")
    for bad in (MlpRegression(max_iter=0), MlpRegression(hidden=()),
                MlpRegression(hidden=(3, 0))):
        with pytest.raises(ConfigError, match=msg):
            bad.fit(z, z[:, 0])


# -- global_linear_fit, LinearModel ---------------------------------------------------------------

def _lstsq_affine(z: np.ndarray, y: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Weighted affine least squares by ``numpy.linalg.lstsq`` on ``sqrt(u) [1, z / c]``, the
    columns divided by their largest magnitude ``c`` (and the slopes by ``c`` again)."""
    c = np.max(np.abs(z), axis=0)
    A = np.hstack([np.ones((z.shape[0], 1)), z / c]) * np.sqrt(u)[:, None]
    coef = np.linalg.lstsq(A, y * np.sqrt(u)[:, None], rcond=None)[0]
    return coef[0], (coef[1:] / c[:, None]).T


def test_global_linear_fit_is_least_squares_on_badly_scaled_inputs() -> None:
    """Seed 15: inputs of scales 1e-6 and 1e6 (unstandardized normal equations would lose the
    small one at rcond 1e-12), two targets; unweighted and weighted (sum 7.3, not 1) against
    lstsq, 1e-9 relative."""
    rng = np.random.default_rng(15)
    z = np.column_stack([rng.uniform(-1e-6, 3e-6, 25), rng.uniform(0.0, 1e6, 25)])
    y = np.column_stack([1.0 + 2e6 * z[:, 0] - 3e-6 * z[:, 1], -z[:, 0] * 1e6])
    y = y + 0.1 * rng.standard_normal((25, 2))
    u = rng.uniform(0.0, 1.0, 25)
    u *= 7.3 / u.sum()
    for w in (None, u):
        fit = global_linear_fit(z, y, w)
        c, J = _lstsq_affine(z, y, np.ones(25) if w is None else w)
        np.testing.assert_allclose(fit.offset, c, rtol=1e-9)
        np.testing.assert_allclose(fit.jacobian, J, rtol=1e-9)
        assert fit.offset.shape == (2,) and fit.jacobian.shape == (2, 2)
    # the model evaluates c + J z
    np.testing.assert_allclose(fit(z[:3]), c + z[:3] @ J.T, rtol=1e-12)


@pytest.mark.parametrize("c", [3.0, 0.1, 2.7])
def test_global_linear_fit_gives_a_constant_input_slope_zero(c: float) -> None:
    """Seed 16: an input that never varies gets slope exactly 0 (minimum norm), unweighted and
    weighted, and also one that varies only where the weight is 0; the other slope and the
    offset are the least squares of the varying input alone (lstsq, 1e-12). The computed mean
    of a column of ``c``'s is off by round-off (4e-16 at 2.7 weighted, 1.4e-17 at 0.1); the old
    code standardized that round-off and gave slopes of 0.09 to 1.5 here."""
    rng = np.random.default_rng(16)
    z = np.column_stack([rng.uniform(0.0, 1.0, 7), np.full(7, c)])
    y = rng.standard_normal((7, 1))
    u = rng.uniform(0.2, 3.0, 7)
    for w in (None, u):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            fit = global_linear_fit(z, y, w)
        c0, J0 = _lstsq_affine(z[:, :1], y, np.ones(7) if w is None else w)
        assert fit.jacobian[0, 1] == 0.0
        np.testing.assert_allclose(fit.jacobian[:, :1], J0, rtol=1e-12)
        np.testing.assert_allclose(fit(z[:1]), c0 + z[:1, :1] @ J0.T, rtol=1e-12)
    z_off = z.copy()
    z_off[-1, 1] = c + 5.0  # varies only on a sample of weight 0
    u0 = np.r_[u[:-1], 0.0]
    fit = global_linear_fit(z_off, y, u0)
    assert fit.jacobian[0, 1] == 0.0
    np.testing.assert_allclose(fit.jacobian[:, :1], _lstsq_affine(z[:-1, :1], y[:-1], u[:-1])[1],
                               rtol=1e-12)


def test_global_linear_fit_large_offsets_and_near_collinear_inputs() -> None:
    """Seed 18. Targets 1e9 + ... and an input 1e6 + U(0, 1) (the centring must act on both:
    exact affine data, slopes to 1e-6, values to 1e-15 relative); inputs collinear up to 1e-6
    relative are rank deficient at ``rcond = 1e-12`` on the normal equations: the minimum-norm
    split ``y = 2 z_1 = 1 z_1 + 1/3 (3 z_1)`` of the documented pseudo-inverse (an exact solver
    would return (2, 0) plus noise)."""
    rng = np.random.default_rng(18)
    z1, z3 = rng.uniform(-1.0, 1.0, 20), 1e6 + rng.uniform(0.0, 1.0, 20)
    u = rng.uniform(0.2, 2.0, 20)
    z = np.column_stack([z1, z3])
    y = (1e9 + 2.0 * z1 + 0.5 * (z3 - 1e6))[:, None]
    z2 = np.column_stack([z1, 3.0 * z1 + 1e-6 * rng.uniform(-1.0, 1.0, 20)])
    for w in (None, u):
        fit = global_linear_fit(z, y, w)
        np.testing.assert_allclose(fit.jacobian, [[2.0, 0.5]], rtol=1e-6)
        np.testing.assert_allclose(fit(z), y, rtol=1e-15)
        split = global_linear_fit(z2, 2.0 * z1[:, None], w)
        np.testing.assert_allclose(split.jacobian, [[1.0, 1.0 / 3.0]], rtol=1e-6)


def test_global_linear_fit_rank_deficient_cases() -> None:
    """One sample gives ``y`` and zero slopes; no samples and bad weights are errors."""
    for w in (None, np.array([2.0])):
        one = global_linear_fit(np.array([[1.0, -4.0]]), np.array([[5.0, 6.0]]), w)
        np.testing.assert_array_equal(one.jacobian, np.zeros((2, 2)))
        np.testing.assert_allclose(one.offset, [5.0, 6.0], rtol=1e-15)
    with pytest.raises(ConfigError, match=full("global_linear_fit needs at least one sample")):
        global_linear_fit(np.zeros((0, 2)), np.zeros((0, 1)))
    msg = full("global_linear_fit's weights must be >= 0 with a positive sum")
    for bad in ([0.0, 0.0], [1.0, -0.5]):
        with pytest.raises(ConfigError, match=msg):
            global_linear_fit(np.eye(2), np.ones((2, 1)), np.array(bad))
    lm = LinearModel(np.array([1.0]), np.array([[2.0, -1.0]]))
    np.testing.assert_array_equal(lm(np.array([[1.0, 1.0], [0.0, 2.0]])), [[2.0], [-1.0]])


# -- kernels ---------------------------------------------------------------------------------

def test_kernel_helpers_closed_forms() -> None:
    np.testing.assert_array_equal(check_bandwidth(0.5, 3), [0.5, 0.5, 0.5])
    assert check_bandwidth([1, 2], 2).dtype == np.float64
    np.testing.assert_array_equal(check_bandwidth([1, 2], 2), [1.0, 2.0])
    np.testing.assert_allclose(metric_bandwidth([2.0, 0.125]), [0.5, 2.0], rtol=1e-15)
    np.testing.assert_allclose(metric_bandwidth([2, 8]), [0.5, 0.25], rtol=1e-15)
    np.testing.assert_allclose(metric_bandwidth(np.diag([8.0, 0.5]), d=2), [0.25, 1.0],
                               rtol=1e-15)
    assert cutoff_radius(np.exp(-2.0)) == pytest.approx(2.0, rel=1e-15)
    assert cutoff_radius(0.5) == pytest.approx(np.sqrt(2.0 * np.log(2.0)), rel=1e-15)
    np.testing.assert_allclose(kernel_weights(np.array([0.0, 2.0, np.inf])),
                               [1.0, np.exp(-1.0), 0.0], rtol=1e-15)
    z = np.column_stack([[0.0, 2.0, 4.0, 6.0], np.full(4, 1.0), [0.0, 0.2, 0.4, 0.6]])
    std0 = np.sqrt(5.0)  # and 0.1 std0 in the last column (below 1)
    np.testing.assert_allclose(suggest_bandwidth(z), [0.2 * std0, 1.0, 0.02 * std0], rtol=1e-14)
    np.testing.assert_allclose(suggest_bandwidth(z, 0.5), [0.5 * std0, 1.0, 0.05 * std0],
                               rtol=1e-14)


def test_kernel_helper_messages() -> None:
    with pytest.raises(ShapeError, match=full("bandwidth must have shape (3,), got shape (2,)")):
        check_bandwidth([1.0, 2.0], 3)
    for bad in ([1.0, 0.0], [1.0, np.inf], [-1.0, 1.0]):
        with pytest.raises(ConfigError, match=full(
                f"bandwidth entries must be positive and finite, got {bad}")):
            check_bandwidth(bad, 2)
    with pytest.raises(ConfigError, match=full(
            "bandwidth entries must be positive and finite, got [2.0, 0.0]")):
        check_bandwidth([2, 0], 2)
    with pytest.raises(ShapeError, match=full("metric D must have shape (2, 2), got shape (2, 3)")):
        metric_bandwidth(np.ones((2, 3)))
    with pytest.raises(ShapeError, match=full("metric D must have shape (any,), got shape "
                                              "(1, 1, 1)")):
        metric_bandwidth(np.ones((1, 1, 1)))
    with pytest.raises(ShapeError, match=full("metric D must have shape (3,), got shape (2,)")):
        metric_bandwidth(np.eye(2), d=3)
    assert metric_bandwidth([1.0, 1.0], d=2).shape == (2,)
    with pytest.raises(ConfigError, match=full(
            "kernel metric D must be diagonal; pass its diagonal or diag(...)")):
        metric_bandwidth([[1.0, 0.0], [1e-300, 1.0]])
    for bad in ([1.0, 0.0], [np.inf, 1.0], [-2.0, 1.0]):
        with pytest.raises(ConfigError, match=full(
                "kernel metric D must be positive definite (all diagonal entries > 0 and "
                f"finite), got diagonal {bad}")):
            metric_bandwidth(bad)
    with pytest.raises(ConfigError, match=full(  # integers are converted to float
            "kernel metric D must be positive definite (all diagonal entries > 0 and "
            "finite), got diagonal [1.0, 0.0]")):
        metric_bandwidth([1, 0])
    for w in (0.0, 1.0):
        with pytest.raises(ConfigError, match=full(f"weight_cutoff must lie in (0, 1), got {w}")):
            cutoff_radius(w)
    msg = full("suggest_bandwidth needs at least one sample and fraction > 0")
    with pytest.raises(ConfigError, match=msg):
        suggest_bandwidth(np.zeros((0, 2)))
    with pytest.raises(ConfigError, match=msg):
        suggest_bandwidth(np.ones((3, 2)), 0.0)
    with pytest.raises(ShapeError, match=full("inputs must have shape (any, any), got shape (3,)")):
        suggest_bandwidth(np.ones(3))


def test_the_regressors_satisfy_the_protocols() -> None:
    z = np.zeros((2, 1))
    for reg in (TabularRegressor(), LwrRegression([1.0]), ExtraTreesRegression(n_trees=1),
                MlpRegression(hidden=(1,), max_iter=1)):
        assert isinstance(reg, Regressor)
        assert isinstance(reg.fit(z, np.zeros(2)), Predictor)
