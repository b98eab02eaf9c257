# %% [markdown]
# # Tutorial 6: VIP learns to aim a cannon in changing situations
#
# Variational inference for policy search (thesis ch. 10, Algorithm 3) on the cannon toy task of
# Sec. 10.5: the situation `s = [d, f]` is the target distance `d` in [0, 10] m and a tail wind
# `f` in [0, 1] N; the movement parameters `w = [alpha, v]` are the launch angle and speed; the
# cost of a shot is `20 (x* - d)^2`.
#
# VIP keeps every episode `<s_i, w_i, C_i>`. For a new situation `s_t` it fits a Gaussian over
# `[s; w]` whose state mean is clamped at `s_t` (a sharp prior), as the I-projection of the
# reward-weighted sample distribution `p_R(i) = v_i exp(-(C_i - V(s_i)) / rho)`, and shoots with
# its conditional `pi(w | s_t)`. Several `(alpha, v)` hit the same target: the I-projection picks
# one of these modes where the M-projection (weighted ML) averages over them.
#
# Run it as a script (`python tutorials/06_vip_cannon.py`) or open it with jupytext.
# `OCSKILLS_TUTORIAL_FAST=1` learns for 150 episodes with 5 VIP iterations per estimate (about
# half a minute); the full mode for 600 episodes with the thesis' 10 (a few minutes).

# %%
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from ocskills.learn.policy_search import VIP, BoxSpace, VIPSettings, optimize_contextual
from ocskills.tasks.cannon import CannonTask

FAST = os.environ.get("OCSKILLS_TUTORIAL_FAST") == "1"
OUT = Path(os.environ.get("OCSKILLS_TUTORIAL_OUT", "tutorial_output"))
OUT.mkdir(parents=True, exist_ok=True)
N_EPISODES = 150 if FAST else 600

task = CannonTask()
space = BoxSpace(*task.param_bounds, names=["angle", "speed"])
contexts = BoxSpace(*task.context_bounds, names=["distance", "wind"])

# %% [markdown]
# ## 1. Learning
# Each iteration draws 10 situations, asks VIP for one shot in each (each situation gets its own
# estimate from the whole history, here the last 300 episodes) and tells it the costs.
# `n_act = 5` and `P_z = 10` are the thesis' values for the cannon.

# %%
settings = VIPSettings(projection="i", n_iterations=5 if FAST else 10, n_act=5, penalty=10)
vip = VIP(space, 2, context_space=contexts, settings=settings, popsize=10, n_history=300, seed=0)
tests = task.sample_context(np.random.default_rng(100), 20)
result = optimize_contextual(vip, task.cost, task.sample_context, n_episodes=N_EPISODES, seed=1)
miss = np.abs(task.impact_position(tests, vip.mean(tests)) - tests[:, 0])
print(f"{result.episodes} episodes: mean miss distance on 20 test situations {miss.mean():.3f} m")
# the box center (45 degrees, 5 m/s) misses these targets by about 3 m on average
assert miss.mean() < (0.5 if FAST else 0.2), miss.mean()

# %% [markdown]
# ## 2. The policy over the situations
# The conditional mean `E[w | s]` of VIP's estimate at every point of a grid of situations, and
# the miss distance of that shot. Where one launch angle serves, VIP keeps it and adapts the
# speed to distance and wind.

# %%
d_grid = np.linspace(0.5, 10.0, 12 if FAST else 20)
f_grid = np.linspace(0.0, 1.0, 6 if FAST else 11)
dd, ff = np.meshgrid(d_grid, f_grid)
grid = np.column_stack([dd.ravel(), ff.ravel()])
w = vip.mean(grid)
grid_miss = np.abs(task.impact_position(grid, w) - grid[:, 0])
fig, axes = plt.subplots(1, 3, figsize=(13, 3.6), constrained_layout=True)
panels = [(np.degrees(w[:, 0]), "launch angle [deg]"), (w[:, 1], "launch speed [m/s]"),
          (grid_miss, "miss distance [m]")]
for ax, (values, title) in zip(axes, panels, strict=True):
    im = ax.pcolormesh(dd, ff, values.reshape(dd.shape), shading="auto")
    fig.colorbar(im, ax=ax)
    ax.set_title(title)
    ax.set_xlabel("target distance d [m]")
axes[0].set_ylabel("wind f [N]")
path = OUT / "06_vip_cannon_policy.png"
fig.savefig(path, dpi=100)
print(f"median miss over the grid {np.median(grid_miss):.3f} m; figure {path}")
if FAST:  # measured in the fast mode (seed 0): median miss 0.25 m, speed rising everywhere
    assert np.median(grid_miss) < 0.4, np.median(grid_miss)
    # farther targets get faster shots at every wind (the angle stays between 20 and 60 deg)
    assert np.all(np.diff(w[:, 1].reshape(dd.shape), axis=1) > 0.0)
