"""Executing motion templates: the caps, the backend check and the deciders' draws.

The tests that kill the survivors of the mutation run of ``movement/templates/``
(docs/mutation/movement_templates_kinematic.md): the default cap of 1000 decisions, caps of 1
accepted and 0 refused, the backend message in full, the uniform decider's parameters spread
over the whole box, and the fixed sequence's parameters as floats.
"""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError, DivergenceError
from ocskills.movement.templates import (
    FixedSequence,
    Segment,
    SigmoidTemplate,
    UniformDecider,
    balance_templates,
    execute,
    run_episode,
    run_template,
    swingup_templates,
)
from ocskills.tasks import make_task


class ShortestPeaks:
    """A decider that never stops: the first allowed template at its box's lower corner."""

    def __init__(self) -> None:
        self.templates = swingup_templates(balance_after="peak_ends")

    def decide(self, x: np.ndarray, last_torque: np.ndarray, allowed: tuple[int, ...], k: int,
               rng: np.random.Generator) -> tuple[int, np.ndarray]:
        p = allowed[0]  # m0, then m3, m4, m1, m2, m3, ...: never the balancer
        return p, self.templates.templates[p].lower.copy()


def test_default_cap_is_1000_decisions(monkeypatch: pytest.MonkeyPatch) -> None:
    # the decision loop alone: each template replaced by one step that stays put (the real
    # execution is tested in test_template_execution.py)
    task = make_task("pendulum-swingup")
    decider = ShortestPeaks()

    def one_step(task: object, template: object, w: np.ndarray, x: np.ndarray,
                 u_last: np.ndarray, step: object, p: int, left: int | None) -> Segment:
        return Segment(p, w, np.stack([x, x]), np.zeros((1, 1)), np.zeros(1), u_last, False)

    monkeypatch.setattr(execute, "run_template", one_step)
    ep = run_episode(task, decider.templates, decider, rng=0)
    assert len(ep.segments) == 1000 and not ep.terminated
    assert [p for p, _ in ep.decisions[:6]] == [0, 3, 4, 1, 2, 3]
    one = run_episode(task, decider.templates, decider, rng=0, max_decisions=1)
    assert len(one.segments) == 1
    cut = run_episode(task, decider.templates, decider, rng=0, max_steps=1)
    assert [s.n_steps for s in cut.segments] == [1]


def test_caps_and_backend_messages(monkeypatch: pytest.MonkeyPatch) -> None:
    task = make_task("pendulum-swingup")
    s = swingup_templates()
    decisions = FixedSequence([(0, [2.0, 4.0, 0.3])])
    for caps in ({"max_decisions": 0}, {"max_steps": 0}):
        with pytest.raises(ConfigError, match=r"^caps must be >= 1, got max_decisions="):
            run_episode(task, s, decisions, **caps)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match=r"^backend 'gpu' not available; valid: symbolic, "
                                          r"mujoco$"):
        run_episode(task, s, decisions, backend="gpu")
    # a task without a MuJoCo twin refuses "mujoco" before anything runs
    monkeypatch.setattr(type(task), "backends", ("symbolic",))
    with pytest.raises(ConfigError, match=r"^backend 'mujoco' not available; valid: symbolic$"):
        run_episode(task, s, decisions, backend="mujoco")


def test_uniform_decider_draws_over_the_whole_box() -> None:
    # 400 draws of m1's (a, o, d) in [0, 5] x [0.1, 10] x [0.05, 2]: each mean within 4
    # standard errors of the box's centre and the largest draw in the top tenth (seed 0)
    s = swingup_templates()
    decider = UniformDecider(s)
    rng = np.random.default_rng(0)
    choices = [decider.decide(np.zeros(2), np.zeros(1), (1,), 0, rng) for _ in range(400)]
    draws = np.array([c[1] for c in choices if c is not None])
    assert draws.shape == (400, 3)
    lo, hi = s.templates[1].lower, s.templates[1].upper
    assert np.all(draws >= lo) and np.all(draws <= hi)
    se = (hi - lo) / np.sqrt(12.0 * 400)
    assert np.all(np.abs(draws.mean(axis=0) - (lo + hi) / 2) < 4 * se)
    assert np.all(draws.max(axis=0) > hi - 0.1 * (hi - lo))


def test_fixed_sequence_returns_float_parameters() -> None:
    seq = FixedSequence([(0, [2, 4, 1])])
    p, w = seq.decide(np.zeros(2), np.zeros(1), (0,), 0, np.random.default_rng(0))  # type: ignore[misc]
    assert p == 0 and w.dtype == np.float64
    np.testing.assert_array_equal(w, [2.0, 4.0, 1.0])
    assert seq.decide(np.zeros(2), np.zeros(1), (0,), 1, np.random.default_rng(0)) is None


class Recorder:
    """A decider that plays ``decisions`` and records the state and last torque it is given."""

    def __init__(self, decisions: list[tuple[int, list[float]]]) -> None:
        self.inner = FixedSequence(decisions)
        self.seen: list[tuple[np.ndarray, np.ndarray]] = []

    def decide(self, x: np.ndarray, last_torque: np.ndarray, allowed: tuple[int, ...], k: int,
               rng: np.random.Generator) -> tuple[int, np.ndarray] | None:
        self.seen.append((np.array(x), np.array(last_torque)))
        return self.inner.decide(x, last_torque, allowed, k, rng)


def test_decisions_see_the_state_and_the_last_torque() -> None:
    # decision k gets the last state of segment k - 1 and its last applied torque (zeros (n_u,)
    # at the start, also stored as the first segment's u_t); exact
    task = make_task("pendulum-swingup")
    rec = Recorder([(0, [2.0, 4.0, 0.3]), (3, [4.0, 1.0, 0.4]), (4, [3.0, 0.5])])
    ep = run_episode(task, swingup_templates(), rec, rng=0)
    np.testing.assert_array_equal(rec.seen[0][0], [np.pi, 0.0])
    np.testing.assert_array_equal(rec.seen[0][1], np.zeros(1))
    np.testing.assert_array_equal(ep.segments[0].last_torque, np.zeros(1))
    for k in (1, 2):
        np.testing.assert_array_equal(rec.seen[k][0], ep.segments[k - 1].states[-1])
        np.testing.assert_array_equal(rec.seen[k][1], ep.segments[k - 1].controls[-1])


def test_the_seed_gives_the_start_state_and_the_draws() -> None:
    # random start angles: the episode starts at task.initial_state of the seed's generator,
    # and the same seed repeats the episode exactly (the decider draws from that generator)
    task = make_task("pendulum-swingup", random_start=True)
    s = swingup_templates()
    a = run_episode(task, s, UniformDecider(s), rng=7, max_steps=60)
    b = run_episode(task, s, UniformDecider(s), rng=7, max_steps=60)
    np.testing.assert_array_equal(a.states[0], task.initial_state(np.random.default_rng(7)))
    np.testing.assert_array_equal(a.states, b.states)
    c = run_episode(task, s, UniformDecider(s), rng=8, max_steps=60)
    assert not np.array_equal(a.states[0], c.states[0])


def test_mujoco_backend_runs_every_template_in_the_simulator(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # one simulator step function per decision, built at the decision state, and every control
    # step goes through it; the two backends agree to round-off here (1e-12)
    task = make_task("pendulum-swingup")
    s = swingup_templates()
    starts: list[np.ndarray] = []
    calls: list[int] = []
    real = execute.simulator_step

    def spy(simulator: object, x: np.ndarray) -> object:
        starts.append(np.array(x))
        step = real(simulator, x)  # type: ignore[arg-type]

        def counted(x: np.ndarray, u: np.ndarray, t: int) -> np.ndarray:
            calls.append(t)
            return step(x, u, t)
        return counted

    monkeypatch.setattr(execute, "simulator_step", spy)
    decisions = FixedSequence([(0, [2.0, 4.0, 0.3]), (3, [4.0, 1.0, 0.4]), (4, [3.0, 0.5])])
    ep = run_episode(task, s, decisions, rng=0, backend="mujoco")
    assert len(starts) == 3 and len(calls) == 6 + 8 + 10
    for k in range(3):
        np.testing.assert_array_equal(starts[k], ep.segments[k].states[0])
    sym = run_episode(task, s, decisions, rng=0)
    np.testing.assert_allclose(ep.states, sym.states, atol=1e-12)
    calls.clear()
    run_episode(task, s, decisions, rng=0)
    assert calls == []  # the symbolic backend builds no simulator step


def test_a_fall_ends_the_template_with_its_event_cost(monkeypatch: pytest.MonkeyPatch) -> None:
    # balance2 pushed by 40 N with zero gains falls at step 26 (the 26th state outside the
    # joint ranges): the segment stops there, is terminated, and its last cost is the fall's
    # 2000 (T_fall - 5)^2 of ch. 10.5.1 (no torque cost: u = 0); the hooks get (x_t, u_t,
    # x_{t+1}, t) of the segment; round-off 1e-9
    task = make_task("balance2-push", cost="ch10.5.1", push=40.0)
    b = balance_templates(hold=task.duration)
    seen: list[tuple[np.ndarray, np.ndarray, np.ndarray, int]] = []
    times: list[int] = []
    real_event, real_step = task.event_cost, task.step_cost

    def event(x: np.ndarray, u: np.ndarray, x_next: np.ndarray, t: int) -> float:
        seen.append((np.array(x), np.array(u), np.array(x_next), t))
        return real_event(x, u, x_next, t)

    def step_cost(x: np.ndarray, u: np.ndarray, t: int) -> float:
        times.append(t)
        return real_step(x, u, t)

    monkeypatch.setattr(task, "event_cost", event)
    monkeypatch.setattr(task, "step_cost", step_cost)
    ep = run_episode(task, b, FixedSequence([(0, [0.0] * 8)]), rng=0,
                     max_steps=task.horizon_steps)
    seg = ep.segments[0]
    assert seg.n_steps == 26 and seg.terminated and ep.terminated
    assert task.fallen(seg.states[-1]) and not task.fallen(seg.states[-2])
    assert seg.step_costs[-1] == pytest.approx(2000.0 * (0.26 - 5.0) ** 2, abs=1e-9)
    np.testing.assert_array_equal(seg.step_costs[:-1], 0.0)
    assert times == list(range(26)) and [e[3] for e in seen] == list(range(26))
    for t, (x, u, x_next, _) in enumerate(seen):
        np.testing.assert_array_equal(x, seg.states[t])
        np.testing.assert_array_equal(u, seg.controls[t])
        np.testing.assert_array_equal(x_next, seg.states[t + 1])


class StopsBelow(SigmoidTemplate):
    """m3 with a state condition: it stops once the angle is below 3 rad."""

    def condition(self, x: np.ndarray) -> bool:
        return bool(x[0] < 3.0)


def test_the_state_condition_stops_a_template() -> None:
    # c_p's state part: the template ends at the first state where it holds, not terminated
    task = make_task("pendulum-swingup")
    m = StopsBelow("m3", "ascending", -1.0, np.array([0.0, 0.1, 0.05]),
                   np.array([5.0, 10.0, 2.0]))
    seg = run_template(task, m, np.array([4.0, 1.0, 2.0]), np.array([np.pi, 0.0]), [0])  # type: ignore[arg-type]
    assert 1 <= seg.n_steps < 40 and not seg.terminated
    assert seg.states[-1, 0] < 3.0 and np.all(seg.states[:-1, 0] >= 3.0)
    assert seg.template == 0 and seg.last_torque.dtype == np.float64


def test_a_diverging_template_is_named() -> None:
    task = make_task("pendulum-swingup")
    m3 = swingup_templates().templates[3]

    def nan_step(x: np.ndarray, u: np.ndarray, t: int) -> np.ndarray:
        return x * np.nan

    with pytest.raises(DivergenceError, match=r"^template 'm3' produced a non-finite state at "
                                              r"step 0$"):
        run_template(task, m3, np.array([4.0, 1.0, 0.4]), np.array([np.pi, 0.0]), np.zeros(1),
                     step=nan_step)


def test_episode_end_and_index_checks() -> None:
    # m5 ending exactly at the cap has run its whole hold: the episode is terminated
    task = make_task("pendulum-swingup")
    s = swingup_templates()
    decisions = [(0, [2.0, 4.0, 0.3]), (3, [4.0, 1.0, 0.4]), (4, [3.0, 0.5]), (5, [10.0, 2.0])]
    ep = run_episode(task, s, FixedSequence(decisions), rng=0, max_steps=424)
    assert [g.n_steps for g in ep.segments] == [6, 8, 10, 400] and ep.terminated
    with pytest.raises(ConfigError, match=r"^the episode has no decision \(the decider stopped "
                                          r"at once\)$"):
        run_episode(task, s, FixedSequence([]))
    for bad in (1.5, True, -1, 6):
        with pytest.raises(ConfigError, match=rf"^template index {bad!r} outside 0 \.\. 5$"):
            s.check_next(0, bad)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match=r"^template 'm3' is not allowed at the start; "
                                          r"allowed: m0$"):
        s.check_next(None, 3)
