# %% [markdown]
# # Tutorial 7: motion templates swing up the pendulum
#
# Motion templates (thesis ch. 7) are parametrized, temporally extended actions: a template
# `m_p` has parameters `w_p` in a box, a torque profile `u_p(s, t; w_p)` (`t` the time since it
# started) and a duration. An episode is a sequence of templates chosen by an RL agent, each
# from the successors the previous one allows. For the pendulum swing-up (Table 7.1):
#
# - `m0` starts a positive peak (its descending half), `m1`/`m3` are the ascending halves of a
#   positive/negative peak, `m2`/`m4` their descending halves, which start at the last torque
#   `u_t` (so their state is extended by `u_t`), and `m5` is a PD balancer that ends the episode;
# - after `m0` the peaks follow in the order `m3, m4, m1, m2, m3, ...`, or `m5`.
#
# The learner is SMDP LAWER (Sec. 7.4): one optimized-LAWER model `Q^p`, `V^p` per template
# (targets discounted by `exp(-beta d)`), the template chosen by a soft-max over the `V^p`,
# parameters from a Gaussian policy per template.
#
# The last section builds the 2-link template sets (Secs. 7.5.1.2 and 7.5.2) and shows the two
# balancing strategies the ch. 7.5.2 learner has to choose between.
#
# `OCSKILLS_TUTORIAL_FAST=1` learns 2 data collections of 4 episodes (about a minute on a
# loaded machine); the full mode 8 collections of 20 episodes.

# %%
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from ocskills.experiments.ch07_templates.learners import mt_learner
from ocskills.experiments.framework.registry import get_experiment
from ocskills.learn.value import WrappedAngles, learn_templates
from ocskills.movement.templates import (
    FixedSequence,
    balance_templates,
    run_episode,
    swingup_templates,
)
from ocskills.tasks import make_task

FAST = os.environ.get("OCSKILLS_TUTORIAL_FAST") == "1"
OUT = Path(os.environ.get("OCSKILLS_TUTORIAL_OUT", "tutorial_output"))
OUT.mkdir(parents=True, exist_ok=True)

task = make_task("pendulum-swingup", c2=0.075)
templates = swingup_templates(hold=10.0)
n_steps = 200  # 10 s episodes
print(templates.names, {templates.names[p]: [templates.names[q] for q in nxt]
                        for p, nxt in templates.successors.items()})

# %% [markdown]
# ## 1. A swing-up by hand
# One strong negative peak after `m0`, then the balancer: `m0 (a, o, d) -> m3 -> m4 -> m5`.
# The pendulum starts hanging down (`q = pi`); "at the top" means `|q| < 0.3 rad`.

# %%
hand = FixedSequence([(0, [5.0, 10.0, 0.4]), (3, [5.0, 10.0, 0.6]), (4, [10.0, 0.6]),
                      (5, [20.0, 5.0])])
episode = run_episode(task, templates, hand, rng=0, max_steps=n_steps)
hand_return = -float(np.sum(episode.step_costs))
angles = WrappedAngles(1)(episode.states)[:, 0]
hanging_return = -task.dt * n_steps * np.pi**2  # zero torque: the cost of hanging still
print(f"hand-made: return {hand_return:.1f} (hanging still: {hanging_return:.1f}), "
      f"final angle {angles[-1]:.3f} rad")
assert abs(angles[-1]) < 0.3 and np.all(np.abs(angles[-40:]) < 0.3)  # balanced at the top
assert hand_return > hanging_return / 4

# %% [markdown]
# ## 2. Learning the sequence
# `mt_learner` builds the SMDP LAWER learner of the `ch7-swingup1` experiment (tree-based state
# kernels, Sec. 7.4.1) from its budget; `learn_templates` runs the cycles of Sec. 7.5: `L`
# exploring episodes and one greedy episode per data collection, FQI, and the greedy
# evaluation. As in the thesis, `m5` "is always the final template and runs for 20 s" (the
# `ch7-swingup1` budget's `balance_hold`): templates start within the 10 s horizon and a chosen
# `m5` runs its 20 s to the end (`finish_final=True`); the returns are summed over the first
# 10 s (`return_steps`), the window flat RL is judged on.

# %%
config = dict(get_experiment("ch7-swingup1").budgets["default"])
config.update({"cycles": 2, "episodes": 4, "iterations": 3, "n_opt": 50, "m_opt": 50,
               "n_trees": 20} if FAST else {"cycles": 8, "episodes": 20})
learner = mt_learner(config, "tree", seed=0)
records = learn_templates(learner, task, int(config["cycles"]), int(config["episodes"]),
                          WrappedAngles(1), max_steps=n_steps, rng=0, finish_final=True,
                          return_steps=n_steps)
for r in records:
    names = [templates.names[s.template] for s in r.greedy_episode.segments]
    print(f"cycle {r.cycle}: {r.n_samples} template transitions, greedy return "
          f"{r.greedy_return:.1f}: {' '.join(names)}")
final = records[-1].greedy_episode

# every learned decision respects the successor relation and the segments tile the episode
previous = None
for seg in final.segments:
    templates.check_next(previous, seg.template)
    previous = seg.template
assert sum(s.n_steps for s in final.segments) == final.controls.shape[0]
assert sum(s.n_steps for s in final.segments[:-1]) < n_steps  # every template starts in 10 s
assert records[-1].greedy_return > hanging_return  # better than hanging still

# %% [markdown]
# ## 3. Torques and their template decomposition (Fig. 7.1)

# %%
fig, axes = plt.subplots(1, 2, figsize=(12, 3.8))
for ax, (ep, title) in zip(axes, ((episode, f"by hand: {hand_return:.1f}"),
                                  (final, f"learned: {records[-1].greedy_return:.1f}")),
                           strict=True):
    u = ep.controls[:, 0]
    ax.plot(np.arange(u.size) * task.dt, u, "k")
    start = 0.0
    for j, seg in enumerate(ep.segments):
        length = seg.n_steps * task.dt
        ax.axvspan(start, start + length, color=f"C{j % 10}", alpha=0.2)
        ax.text(start + length / 2, 5.3, templates.names[seg.template], ha="center",
                fontsize=7)
        start += length
    ax.set_ylim(-6, 6)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("torque [Nm]")
    ax.set_title(title)
fig.tight_layout()
path = OUT / "07_motion_templates.png"
fig.savefig(path, dpi=100)
print(f"wrote {path}")
assert path.exists()

# %% [markdown]
# ## 4. Two links: the swing-up and balancing sets
# For the 2-link pendulum every peak gets a height and an offset for the second joint
# (`(a1, o1, a2, o2, d)`: 5 parameters for m0/m1/m3, `(o1, o2, d)` for m2/m4, which start each
# joint at its own last torque) and the balancer two 2 x 2 gain matrices (8). The balancing set
# of Sec. 7.5.2 has `m0`, a regulator to upright (8 gains), and `m1`, a regulator to a
# set-point `q*` for a duration `d` (8 gains + 2 set-points + `d` = 11); an episode starts with
# either, and `m1` is followed by `m0`. With the regulator's gains, `m0` alone (the ankle
# strategy) holds the human-sized `balancer2` after a 10 Ns push and falls after 25 Ns, where
# the ankle torque (70 Nm) is too small: the regime where the thesis learned the ankle-hip
# strategy (bend the hip fast with `m1`, then `m0`).

# %%
two = swingup_templates(n_joints=2)
print({two.names[p]: two.templates[p].k for p in range(len(two))})
assert [m.k for m in two.templates] == [5, 5, 3, 5, 3, 8]

balance = balance_templates(hold=5.0)
assert [m.k for m in balance.templates] == [8, 11]
assert balance.allowed(None) == (0, 1) and balance.allowed(1) == (0,)
gains = [1250.0, 350.0, -1600.0, 60.0, 460.0, 140.0, -570.0, -50.0]  # K1, K2 row-major
fig, axes = plt.subplots(1, 2, figsize=(12, 3.8), sharey=True)
outcome = {}
for ax, push in zip(axes, (10.0, 25.0), strict=True):
    push_task = make_task("balance2-push", cost="ch7.5.2", push=push)
    ep = run_episode(push_task, balance, FixedSequence([(0, gains)]), rng=0,
                     max_steps=push_task.horizon_steps)
    outcome[push] = ep.segments[-1].terminated
    t = np.arange(ep.states.shape[0]) * push_task.dt
    ax.plot(t, ep.states[:, 0], label="ankle")
    ax.plot(t, ep.states[:, 1], label="hip")
    ax.set_title(f"m0 alone after {push:.0f} Ns: {'falls' if outcome[push] else 'stands'}")
    ax.set_xlabel("time [s]")
    ax.legend()
axes[0].set_ylabel("joint angle [rad]")
fig.tight_layout()
path2 = OUT / "07_balance_strategies.png"
fig.savefig(path2, dpi=100)
print(f"wrote {path2}; fallen: {outcome}")
assert outcome == {10.0: False, 25.0: True}
