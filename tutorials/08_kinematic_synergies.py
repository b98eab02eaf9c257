# %% [markdown]
# # Tutorial 8: kinematic synergies balance a HOAP-2-like humanoid in MuJoCo
#
# Thesis ch. 6. Two *kinematic synergies* put the 12 leg joints of a 25-joint humanoid under
# two parameters: `s_x` moves the projected centre of mass (pCoM) forward and backward, `s_y`
# (the thesis' `s_z`) sideways; `s = +-1` are the borders of the double-support polygon
# (9.5 cm x 14.3 cm).
#
# 1. **the initial posture** `q_init`: the pCoM at the centre of the polygon, arms spread;
# 2. **the tables**: for each direction, starting at `s = 0`, step 1 moves the pCoM to the next
#    table point with the torso upright, step 2 brings the right foot back to its pose relative
#    to the left one (Fig. 6.4); here with placo's QPs, which keep the joint limits;
# 3. **superposition**: `q(s) = q_init + dq_x(s_x) + dq_y(s_y)`;
# 4. **the closed loop** (Fig. 6.9): the CoP from the 8 sole sensors, a PD law on `s` (eq. (6.7),
#    `K_I = 0`) every 8 ms, the look-up, position servos, MuJoCo steps of 2 ms;
# 5. **the surfboard** (Sec. 6.4.1, Figs. 6.10, 6.11): the robot on a platform tilting about two
#    axes, with winds on the torso, without and with the balance loops, and rendered pictures.
#
# Run it as a script (`python tutorials/08_kinematic_synergies.py`) or open it with jupytext.
# `OCSKILLS_TUTORIAL_FAST=1` builds coarse tables (20 intervals instead of the thesis' 80) and
# simulates the set-point step for 4 s instead of 8 s.

# %%
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from ocskills.core.exceptions import RenderError
from ocskills.core.seeding import make_rng
from ocskills.movement.synergies.kinematic import (
    Gains,
    build_synergies,
    initial_posture,
    run_balance,
    synergy_twin,
)
from ocskills.robots.hoap2 import SYNERGY_POSTURE, hoap2
from ocskills.sim.surfboard import Surfboard, Wind, tilt_quaternion, tilt_trajectory
from ocskills.sim.tree_render import render_tree_offscreen

FAST = os.environ.get("OCSKILLS_TUTORIAL_FAST") == "1"
OUT = Path(os.environ.get("OCSKILLS_TUTORIAL_OUT", "tutorial_output"))
OUT.mkdir(parents=True, exist_ok=True)
INTERVALS, DURATION = (20, 4.0) if FAST else (80, 8.0)

setup = initial_posture(hoap2(), SYNERGY_POSTURE)
print("polygon centre", setup.polygon.center, "half extents [cm]", setup.polygon.half * 100)
print("joints under the synergies:", ", ".join(setup.synergy_joints))

# %% [markdown]
# ## 1. The two look-up tables
# Each entry reaches its pCoM target (residual below 1 um) with the feet in place. Sideways the
# hip-roll range (-21 deg, a HOAP-2 figure) stops the table before the border: the reached range
# is printed.

# %%
synergies = build_synergies(setup, "placo", INTERVALS)
for name, table in (("x", synergies.x), ("y", synergies.y)):
    print(f"Phi_{name}: s in [{table.s_range[0]:+.3f}, {table.s_range[1]:+.3f}], "
          f"max pCoM residual {table.residuals[:, 0].max():.1e} m")
    assert table.residuals[:, 0].max() < 1e-6 and table.residuals[:, 1].max() < 1e-6
assert synergies.x.s_range == (-1.0, 1.0)

# %% [markdown]
# ## 2. The closed loop: a CoP set-point step
# The robot stands still for 1 s, then the CoP reference jumps to (1 cm, 1.5 cm). The gains are
# one of the thesis' settings, `K_P = 50` [1/(m s)], `K_D = 0`; the measured CoP is low-pass
# filtered (0.2 s) before the PD law, without which this loop is unstable (see the README).

# %%
target = np.array([0.01, 0.015])
run = run_balance(synergy_twin(setup), setup, synergies, DURATION, gains=Gains(50.0, 0.0),
                  reference=lambda t: target if t >= 1.0 else np.zeros(2), cop_filter=0.2)
late = run.t >= DURATION - 1.0
error = float(np.max(np.linalg.norm(run.cop[late] - target, axis=1)))
print(f"fell: {run.fell}; CoP error over the last second {error * 1000:.3f} mm; "
      f"s = {run.s[-1].round(3)}")
assert not run.fell and error < 1e-3

# %%
fig, axes = plt.subplots(2, 2, figsize=(10, 6))
for col, name in enumerate(("x (forward)", "y (sideways)")):
    axes[0, col].plot(run.t, run.cop[:, col] * 100, label="measured CoP")
    axes[0, col].plot(run.t, run.reference[:, col] * 100, "k--", label="reference")
    axes[0, col].set_ylabel("CoP [cm]")
    axes[0, col].set_title(name)
    axes[0, col].legend()
    axes[1, col].plot(run.t, run.s[:, col])
    axes[1, col].set_ylabel(f"s_{'xy'[col]}")
    axes[1, col].set_xlabel("t [s]")
fig.tight_layout()
fig.savefig(OUT / "08_kinematic_synergies.png", dpi=100)

# %% [markdown]
# ## 3. Balancing on the surfboard
# The platform under the feet tilts about both axes along low-pass-filtered random steps (up to
# 0.25 rad here; triple pole at 0.997 per 2 ms step), and the wind pushes the torso: 5 N
# sideways over [1 s, 3 s], then 5 N forward and 5 N sideways the other way from 4 s (the
# thesis' winds W1 and W2 on a compressed time scale: `ocskills reproduce ch6-surfboard` runs
# its 25 s). The same tilts and winds twice: with the servo targets held at `q_init` (no
# control), and with the two PD loops.

# %%
dt, surf_duration = 0.002, 6.0
steps = int(round(surf_duration / dt)) + 1
tilts = tilt_trajectory(make_rng(0), steps, dt, 0.25, (1.0, 4.0), 0.997)
winds = [Wind((0.0, 5.0, 0.0), 1.0, 3.0), Wind((5.0, -5.0, 0.0), 4.0, 6.0)]
twin = synergy_twin(setup, dt, platform=True)
surf = {name: run_balance(twin, setup, synergies, surf_duration, gains=gains,
                          perturb=Surfboard(twin, tilts, winds), cop_filter=0.2)
        for name, gains in (("without control", None), ("with control", Gains(50.0, 0.0)))}
for name, r in surf.items():
    print(f"{name}: fell {r.fell}" + (f" at {r.fall_time:.2f} s" if r.fell else "")
          + f"; largest |CoP| {(np.abs(r.cop).max(axis=0) * 100).round(2)} cm")
assert surf["without control"].fell and not surf["with control"].fell
assert np.all(np.abs(surf["with control"].cop) <= setup.polygon.half + 0.005)  # inside

# %%
fig, axes = plt.subplots(3, 2, figsize=(10, 7), sharex=True)
tilt_t = np.arange(steps) * dt
for col, name in enumerate(("x (forward)", "y (sideways)")):
    axes[0, col].plot(tilt_t, np.degrees(tilts[:, 1 - col]), "k")
    axes[0, col].set_ylabel(f"tilt about {'yx'[col]} [deg]")
    axes[0, col].set_title(name)
    for (label, r), style in zip(surf.items(), ("r--", "b-"), strict=True):
        axes[1, col].plot(r.t, r.cop[:, col] * 100, style, label=label)
        axes[2, col].plot(r.t, r.s[:, col], style)
    axes[1, col].set_ylabel("CoP [cm]")
    axes[1, col].legend(fontsize=8)
    axes[2, col].set_ylabel(f"s_{'xy'[col]}")
    axes[2, col].set_xlabel("t [s]")
fig.tight_layout()
fig.savefig(OUT / "08_surfboard.png", dpi=100)

# %% [markdown]
# Without control the CoP creeps to the polygon's border as the platform tilts and the robot
# tips over at the second wind. With control `s` leans against the tilt; at the second wind's
# onset `s_x` reaches its border (-1) and the CoP touches the toes for a moment: the synergy's
# range, not the gains, bounds the correction there (in the fast mode's tables).
#
# Pictures (MuJoCo's off-screen renderer, a stick figure of the robot on the platform) of the
# run with control, where this machine can make an OpenGL context (`MUJOCO_GL=egl` or
# `osmesa`).

# %%
shot_times = [0.5, 2.0, 3.5, 5.0]
balanced = surf["with control"]
rows = [int(round(t / 0.008)) for t in shot_times]
try:
    frames = render_tree_offscreen("hoap2", balanced.qpos[rows], np.array(
        [tilt_quaternion(tilts[int(round(t / dt))]) for t in shot_times]))
except RenderError as exc:
    print("no pictures:", exc)
else:
    fig, axes = plt.subplots(1, len(frames), figsize=(3 * len(frames), 3.3))
    for ax, frame, t in zip(axes, frames, shot_times, strict=True):
        ax.imshow(frame)
        ax.set_title(f"t = {t:.1f} s (with control)")
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(OUT / "08_surfboard_snapshots.png", dpi=100)
