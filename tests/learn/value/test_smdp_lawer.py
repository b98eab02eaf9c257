"""SMDP LAWER (Sec. 7.4) on a small semi-MDP whose values and best parameters are known."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pytest

from ocskills.core.exceptions import BoundsError, ConfigError, NonFiniteError, UnknownNameError
from ocskills.core.types import FloatArray
from ocskills.learn.value import (
    SmdpLawer,
    TemplateLawer,
    TemplateLawerSettings,
    Transitions,
    WrappedAngles,
    learn_templates,
)
from ocskills.movement.templates import (
    MotionTemplate,
    PDBalancer,
    TemplateSet,
    balance_templates,
    swingup_templates,
)
from ocskills.tasks import make_task

BETA, D_A, D_B = 0.2, 3, 2


@dataclass(frozen=True)
class Level(MotionTemplate):
    """A one-parameter template (constant torque ``w`` for 1 s)."""

    name: str
    lower: FloatArray
    upper: FloatArray
    parameter_names: tuple[str, ...] = ("w",)

    def torque(self, x: FloatArray, t: float, w: FloatArray, u_last: FloatArray) -> FloatArray:
        """The parameter."""
        return np.asarray(w, dtype=np.float64)

    def duration(self, w: FloatArray) -> float:
        """1 s."""
        return 1.0


def template_set() -> TemplateSet:
    """A (w in [0, 1]) then the episode-ending B."""
    return TemplateSet((Level("A", np.zeros(1), np.ones(1)),
                        PDBalancer("B", np.zeros(2), np.ones(2))), 0, {0: (1,), 1: ()})


def semi_mdp(seed: int = 0, n_a: int = 300, n_b: int = 100) -> Transitions:
    """A: r = -(w - s)^2 - s over d = 3 steps, s' = s; B: r = -0.6, d = 2, terminal (dt = 1 s).

    So V^B(s) = -0.6, Q^A(s, w) = -(w - s)^2 - s - 0.6 exp(-0.6), V^A(s) = -s - 0.6 exp(-0.6)
    at w*(s) = s: A is the better first template for s < 0.6 (1 - exp(-0.6)) = 0.27.
    """
    rng = np.random.default_rng(seed)
    s = rng.uniform(0.0, 1.0, n_a + n_b)
    w = rng.uniform(0.0, 1.0, n_a)
    z = np.column_stack([s, np.zeros_like(s)])
    actions = np.zeros((n_a + n_b, 2))
    actions[:n_a, 0] = w
    actions[n_a:] = rng.uniform(0.0, 1.0, (n_b, 2))
    rewards = np.concatenate([-((w - s[:n_a]) ** 2) - s[:n_a], np.full(n_b, -0.6)])
    return Transitions(
        z, actions, rewards, z.copy(), np.array([D_A] * n_a + [D_B] * n_b),
        np.array([False] * n_a + [True] * n_b), np.array([0] * n_a + [1] * n_b),
    )


def learner(kernel: str) -> SmdpLawer:
    ts = template_set()
    models = [
        TemplateLawer(m.lower, m.upper, TemplateLawerSettings(
            kernel=kernel, state_metric=(30.0,), param_metric=(30.0,) * m.k, n_opt=300,
            m_opt=100, n_trees=30, n_min=20, seed=p))
        for p, m in enumerate(ts.templates)
    ]
    fqi = SmdpLawer(ts, models, n_s=1, beta=BETA, dt=1.0, iterations=3, seed=0)
    fqi.add(semi_mdp())
    fqi.fit()
    return fqi


@pytest.mark.parametrize("kernel", ["gauss", "tree"])
def test_values_parameters_and_selection(kernel: str) -> None:
    # V^A(s) = -s - 0.6 exp(-0.6): LAWER's soft max lies a little below the max (tolerance
    # 0.04), V^B = -0.6 (0.01), mu_A(s) = s (0.12: the best sampled w nearby, out of w in
    # [0, 1]); the greedy template is A at s = 0.05 and B at s = 0.8 (margins 0.22, 0.53);
    # seed-0 data, 300 ascent steps
    fqi = learner(kernel)
    s = np.linspace(0.2, 0.8, 7)
    z = np.column_stack([s, np.zeros(7)])
    v = fqi.template_values(z)
    np.testing.assert_allclose(v[0], -s - 0.6 * np.exp(-0.2 * D_A), atol=0.04)
    np.testing.assert_allclose(v[1], -0.6, atol=0.01)
    np.testing.assert_allclose(fqi.values_after(z, [0] * 7), v[1], atol=1e-12)  # A -> B only
    mu = fqi.lawer_models[0].greedy(s[:, None])[1][:, 0]
    np.testing.assert_allclose(mu, s, atol=0.12)
    rng = np.random.default_rng(0)
    greedy = fqi.decider(explore=False)
    low = greedy.decide(np.array([0.05]), np.zeros(1), (0, 1), 0, rng)
    high = greedy.decide(np.array([0.8]), np.zeros(1), (0, 1), 0, rng)
    assert low is not None and low[0] == 0 and low[1][0] == pytest.approx(0.05, abs=0.1)
    assert high is not None and high[0] == 1


def test_exploring_decisions_stay_in_the_box() -> None:
    # w ~ N(mu(s), sigma^2(s)) clipped to W_p; the soft-max picks both templates (seed 2)
    fqi = learner("gauss")
    rng = np.random.default_rng(2)
    dec = fqi.decider(explore=True)
    picks = [dec.decide(np.array([0.25]), np.zeros(1), (0, 1), 0, rng) for _ in range(200)]
    chosen = {p for p, _ in (d for d in picks if d is not None)}
    assert chosen == {0, 1}
    ws = np.array([w[0] for d in picks if d is not None for p, w in [d] if p == 0])
    assert ws.min() >= 0.0 and ws.max() <= 1.0 and ws.std() > 0.0


def test_prior_before_data() -> None:
    # no data: pi_p is the initial N(center, (width / 4)^2), exactly
    model = TemplateLawer(np.zeros(2), np.array([2.0, 4.0]),
                          TemplateLawerSettings(param_metric=(1.0, 1.0)))
    mean, std = model.distribution(np.zeros((3, 2)))
    np.testing.assert_array_equal(mean, np.tile([1.0, 2.0], (3, 1)))
    np.testing.assert_array_equal(std, np.tile([0.5, 1.0], (3, 1)))


def test_bad_input() -> None:
    ts = template_set()
    model = TemplateLawer(np.zeros(1), np.ones(1), TemplateLawerSettings(
        kernel="gauss", state_metric=(30.0,), param_metric=(1.0,)))
    with pytest.raises(BoundsError, match="outside the box"):
        model.fit(np.zeros((2, 1)), np.array([[0.5], [1.5]]), np.zeros(2))
    with pytest.raises(ConfigError, match="fit it first"):
        model.greedy(np.zeros((1, 1)))
    with pytest.raises(ConfigError, match="needs its box"):
        SmdpLawer(ts, [model, TemplateLawer(np.zeros(2), np.full(2, 2.0), TemplateLawerSettings(
            param_metric=(1.0, 1.0)))], n_s=1)
    with pytest.raises(ConfigError, match="param_metric needs 2 entries"):
        TemplateLawer(np.zeros(2), np.ones(2), TemplateLawerSettings(param_metric=(1.0,)))
    with pytest.raises(ConfigError, match="unknown state kernel"):
        TemplateLawerSettings(kernel="box")
    with pytest.raises(ConfigError, match="durations must be integers"):
        Transitions(np.zeros((1, 2)), np.zeros((1, 2)), np.zeros(1), np.zeros((1, 2)),
                    np.array([np.nan]), np.array([False]), np.array([0]))
    with pytest.raises(NonFiniteError, match="must be finite"):
        ts.templates[0].check_parameters([np.nan])
    with pytest.raises(ConfigError, match="outside 0 .. 1"):
        TemplateSet(ts.templates, 0, {0: (1, 2), 1: ()})
    with pytest.raises(ConfigError, match="'A' is not allowed after 'A'; allowed: B"):
        ts.check_next(0, 0)


def test_learn_templates_cycles_on_the_swingup() -> None:
    # 2 cycles of 2 exploring + 1 greedy episode of at most 20 steps on the pendulum: the
    # history grows by at least one transition per episode, the record's return is its
    # greedy episode's (exact), and every decision respects the successor relation
    ts = swingup_templates()
    models = [TemplateLawer(m.lower, m.upper, TemplateLawerSettings(
        kernel="tree", param_metric=(1.0,) * m.k, n_opt=10, m_opt=5, n_trees=5, seed=p))
        for p, m in enumerate(ts.templates)]
    fqi = SmdpLawer(ts, models, n_s=2, iterations=2, seed=0)
    task = make_task("pendulum-swingup", c2=0.075)
    records = learn_templates(fqi, task, 2, 2, WrappedAngles(1), max_steps=20, rng=0)
    assert [r.n_episodes for r in records] == [3, 6]
    assert 3 <= records[0].n_samples < records[1].n_samples == len(fqi.history)
    for r in records:
        assert r.greedy_return == -float(np.sum(r.greedy_episode.step_costs))
        previous = None
        for seg in r.greedy_episode.segments:
            ts.check_next(previous, seg.template)
            previous = seg.template
    with pytest.raises(ConfigError, match="cycles >= 1"):
        learn_templates(fqi, task, 0, 2)


def test_learn_templates_over_several_tasks() -> None:
    # one push task per force (Sec. 7.5.2): every cycle collects 1 exploring + 1 greedy episode
    # on each of 2 tasks, the record's return is the mean of the per-task greedy returns (exact)
    # and each task's greedy episode starts from its own push velocity
    ts = balance_templates(hold=0.3)
    models = [TemplateLawer(m.lower, m.upper, TemplateLawerSettings(
        kernel="tree", state_metric=(1.0,) * 4, param_metric=(1e-6,) * m.k, n_opt=10, m_opt=5,
        n_trees=5, seed=p)) for p, m in enumerate(ts.templates)]
    fqi = SmdpLawer(ts, models, n_s=4, iterations=2, dt=0.01, seed=0)
    tasks = [make_task("balance2-push", cost="ch7.5.2", push=f, duration=0.3) for f in (5.0, 20.0)]
    records = learn_templates(fqi, tasks, 2, 1, max_steps=30, rng=0)
    assert [r.n_episodes for r in records] == [4, 8]
    for r in records:
        assert len(r.task_returns) == 2 and len(r.task_episodes) == 2
        assert r.greedy_return == pytest.approx(float(np.mean(r.task_returns)), abs=1e-12)
        for force, task, ep, ret in zip((5.0, 20.0), tasks, r.task_episodes, r.task_returns,
                                        strict=True):
            assert ret == -float(np.sum(ep.step_costs))
            assert np.max(np.abs(ep.states[0, 2:] - task.push_velocity(force))) < 1e-12
        assert r.greedy_episode is r.task_episodes[0]
    with pytest.raises(ConfigError, match="and a task"):
        learn_templates(fqi, [], 1, 1)


def test_reading_options_unsupported_and_advantage_q() -> None:
    # "worst": a state with no data within exp(-d^T D d) > 1e-3 gets the template's worst
    # target, a supported state keeps the kernel's estimate (exact); "targets": the advantages
    # of eq. (7.8) read the samples' targets instead of the fitted Q^p (seed 3)
    rng = np.random.default_rng(3)
    s = rng.uniform(-1.0, 1.0, (40, 2))
    w = rng.uniform(0.0, 1.0, (40, 1))
    y = -((w[:, 0] - s[:, 0]) ** 2) - s[:, 1]
    base = TemplateLawerSettings(kernel="gauss", state_metric=(3.0, 3.0), param_metric=(1.0,),
                                 n_opt=20, m_opt=10)
    queries = np.array([[10.0, 10.0], [0.0, 0.0]])
    fitted = {}
    for name, settings in (("base", base), ("worst", replace(base, unsupported="worst")),
                           ("targets", replace(base, advantage_q="targets"))):
        fitted[name] = TemplateLawer([0.0], [1.0], settings)
        fitted[name].fit(s, w, y)
    v_worst, v_base = fitted["worst"].greedy(queries)[0], fitted["base"].greedy(queries)[0]
    assert v_worst[0] == y.min() and v_base[0] != y.min()
    assert v_worst[1] == v_base[1]
    f_targets, f_base = fitted["targets"].fitted, fitted["base"].fitted
    assert f_targets is not None and f_base is not None
    np.testing.assert_array_equal(f_targets.q_values, y)
    assert np.max(np.abs(f_base.q_values - y)) > 1e-3  # the fit smooths the targets
    with pytest.raises(UnknownNameError, match="unsupported value"):
        replace(base, unsupported="zero")


def test_greedy_after_a_refit_uses_the_new_data() -> None:
    # the per-sample LWR terms kept between greedy queries belong to one fit: after a refit
    # (and after fit_policy) the values and parameters equal those of a model fitted only on
    # the new data, exactly (Gaussian kernel: no random numbers; seed 4; the two data sets'
    # greedy values differ by > 0.1, so a stale cache cannot pass)
    rng = np.random.default_rng(4)
    settings = TemplateLawerSettings(kernel="gauss", state_metric=(3.0, 3.0), param_metric=(1.0,),
                                     n_opt=20, m_opt=10)
    data = []
    for shift in (0.0, 0.7):
        s = rng.uniform(-1.0, 1.0, (40, 2))
        w = rng.uniform(0.0, 1.0, (40, 1))
        data.append((s, w, -((w[:, 0] - s[:, 0] - shift) ** 2) - s[:, 1] - shift))
    queries = np.array([[0.1, -0.2], [0.5, 0.3]])
    both = TemplateLawer([0.0], [1.0], settings)
    both.fit(*data[0])
    v_first, _ = both.greedy(queries)
    both.fit(*data[1])
    v_both, mu_both = both.greedy(queries)
    alone = TemplateLawer([0.0], [1.0], settings)
    alone.fit(*data[1])
    v_alone, mu_alone = alone.greedy(queries)
    np.testing.assert_array_equal(v_both, v_alone)
    np.testing.assert_array_equal(mu_both, mu_alone)
    assert np.max(np.abs(v_first - v_alone)) > 0.1
    for model in (both, alone):
        model.fit_policy()
    np.testing.assert_array_equal(both.distribution(queries)[0], alone.distribution(queries)[0])
