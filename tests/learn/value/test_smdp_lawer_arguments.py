"""SMDP LAWER (Sec. 7.4): defaults, the template models' policies in the decisions, tree seeds.

The semi-MDP of ``test_smdp_lawer.py`` with data of template A only (B has none), the Gaussian
state kernel and no activation ascent (``N_opt = 0``), so the decisions can be replayed: the
greedy decision is ``mu_p(s)`` of the chosen template, the exploring one draws the soft-max
choice and then ``w ~ pi_p`` from the same generator, a template without data draws from its
initial distribution. Seeds are named; equalities are exact (the same calls in the same order).
"""

from __future__ import annotations

import numpy as np
import pytest
from test_smdp_lawer import semi_mdp, template_set

from ocskills.core.exceptions import ConfigError
from ocskills.learn.regression.tree_kernel import fit_tree_kernel
from ocskills.learn.value import SmdpLawer, TemplateLawer, TemplateLawerSettings

SETTINGS = {"kernel": "gauss", "state_metric": (30.0,), "n_opt": 0, "m_opt": 10}


def models() -> list[TemplateLawer]:
    return [TemplateLawer(m.lower, m.upper, TemplateLawerSettings(param_metric=(30.0,) * m.k,
                                                                  **SETTINGS))  # type: ignore[arg-type]
            for m in template_set().templates]


def learner_with_a_only() -> SmdpLawer:
    fqi = SmdpLawer(template_set(), models(), n_s=1, beta=0.2, dt=1.0, iterations=1, seed=0)
    fqi.add(semi_mdp(n_a=40, n_b=0).select(np.arange(40)))
    fqi.fit()
    return fqi


def test_defaults_are_the_explicit_settings() -> None:
    ts = template_set()
    default = SmdpLawer(ts, models(), n_s=1, seed=4)
    explicit = SmdpLawer(ts, models(), n_s=1, beta=0.2, dt=0.05, iterations=50,
                         temperature=1.0, seed=4)
    assert default.gamma == explicit.gamma == pytest.approx(np.exp(-0.01), rel=1e-15)
    assert (default.iterations, default.temperature) == (50, 1.0)
    assert default.rng.random() == explicit.rng.random() == np.random.default_rng(4).random()
    assert default.decider().explore and not default.decider(explore=False).explore
    assert default.lawer_models == default.models and len(default.lawer_models) == 2
    other = models()
    other[1] = TemplateLawer(np.zeros(2), np.array([1.0, 2.0]),
                             TemplateLawerSettings(param_metric=(1.0, 1.0)))
    with pytest.raises(ConfigError, match=r"^the model of template 'B' needs its box W_p$"):
        SmdpLawer(ts, other, n_s=1)


def test_only_templates_with_data_fit_their_policy() -> None:
    fqi = learner_with_a_only()
    a, b = fqi.lawer_models
    assert b.fitted is None and a.fitted is not None
    assert np.all(a.fitted.residuals > 0)  # fit_policy ran for A (zeros before)


def test_greedy_and_exploring_decisions_replay_the_models() -> None:
    fqi = learner_with_a_only()
    a, b = fqi.lawer_models
    x, torque = np.array([0.3]), np.zeros(1)
    zp = fqi.templates.template_state(0, np.concatenate([x, torque])[None, :])
    greedy = fqi.decider(explore=False).decide(x, torque, (0,), 0, np.random.default_rng(1))
    assert greedy is not None and greedy[0] == 0
    np.testing.assert_array_equal(greedy[1], a.greedy(zp)[1][0])
    explorer = fqi.decider(explore=True)
    got = explorer.decide(x, torque, (0,), 0, np.random.default_rng(2))
    replay = np.random.default_rng(2)
    p, z, _ = explorer.choose(x, torque, (0,), replay)
    assert got is not None and got[0] == p == 0
    np.testing.assert_array_equal(got[1], a.sample(zp, replay)[0])
    assert not np.array_equal(got[1], greedy[1])
    # B has no data: its parameters come from the initial N(centre, (width / 4)^2), also when
    # greedy
    for dec in (fqi.decider(explore=False), explorer):
        got = dec.decide(x, torque, (1,), 0, np.random.default_rng(3))
        replay = np.random.default_rng(3)
        p, z, _ = dec.choose(x, torque, (1,), replay)
        assert got is not None and got[0] == p == 1
        draw = np.clip(b.mean_init + b.sigma_init * replay.standard_normal((1, 2)), 0.0, 1.0)
        np.testing.assert_array_equal(got[1], draw[0])


def test_tree_kernel_seeds_and_backend() -> None:
    # the first tree kernel is grown on the targets with the seed drawn from the model's
    # generator (settings.seed = 3) and the settings' backend (seed-5 data)
    rng = np.random.default_rng(5)
    s = rng.uniform(-1.0, 1.0, (30, 2))
    w = rng.uniform(0.0, 1.0, (30, 1))
    y = -((w[:, 0] - s[:, 0]) ** 2) - s[:, 1]
    seed = int(np.random.default_rng(3).integers(2**31 - 1))
    for backend in ("sklearn", "compiled"):
        model = TemplateLawer([0.0], [1.0], TemplateLawerSettings(
            kernel="tree", param_metric=(1.0,), n_opt=0, n_trees=5, n_min=4, seed=3,
            tree_backend=backend))
        model.fit(s, w, y)
        assert model.fitted is not None and model.fitted.trees is not None
        ref = fit_tree_kernel(s, y, 5, 20, 4, seed, backend).matrix(s, s)
        np.testing.assert_array_equal(model.fitted.kernel.toarray(), ref.toarray())
        # queries use the tree kernel too: V^p at the data states is the fit's
        np.testing.assert_allclose(model.greedy(s)[0], model.fitted.values, rtol=0, atol=1e-12)
        model.fit_policy()  # keeps the trees for the queries
        assert model.fitted.trees is not None
        np.testing.assert_allclose(model.greedy(s)[0], model.fitted.values, rtol=0, atol=1e-12)
    # a second fit on the same data grows new trees on the previous V^p, with the next seed
    model = TemplateLawer([0.0], [1.0], TemplateLawerSettings(
        kernel="tree", param_metric=(1.0,), n_opt=0, n_trees=5, n_min=4, seed=3))
    model.fit(s, w, y)
    assert model.fitted is not None
    prev = model.fitted.values
    model.fit(s, w, y)
    gen = np.random.default_rng(3)
    gen.integers(2**31 - 1)
    again = fit_tree_kernel(s, prev, 5, 20, 4, int(gen.integers(2**31 - 1))).matrix(s, s)
    np.testing.assert_array_equal(model.fitted.kernel.toarray(), again.toarray())
    # with ascent steps the trees are refitted to V^p at every refresh but the first (steps
    # 0 and 10 of 20): the kernel is the refitted trees', not the first
    model = TemplateLawer([0.0], [1.0], TemplateLawerSettings(
        kernel="tree", param_metric=(1.0,), n_opt=20, m_opt=10, n_trees=5, n_min=4, seed=3))
    model.fit(s, w, y)
    f = model.fitted
    assert f is not None and f.trees is not None
    np.testing.assert_array_equal(f.kernel.toarray(), f.trees.matrix(s, s).toarray())
    assert not np.array_equal(f.kernel.toarray(), ref.toarray())
    other = fit_tree_kernel(s, y, 5, 20, 4, seed, "sklearn").matrix(s, s).toarray()
    assert not np.array_equal(other, ref.toarray())  # the two backends' trees differ
