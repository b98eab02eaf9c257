"""``ch6-surfboard``: balancing on a tilting platform with winds on the torso (Figs. 6.10, 6.11).

Thesis Sec. 6.4.1. One trial draws the platform's two tilt trajectories (filtered random steps,
:func:`~ocskills.sim.surfboard.tilt_trajectory`, seeded) and runs the HOAP-2 twin standing on the
platform twice over ``duration`` seconds with the same tilts and winds: without balance control
(the servo targets held at ``q_init``) and with the two PD loops of the synergies (eq. (6.7),
``kp``, ``kd``, CoP filter ``cop_filter``; reference: the polygon's centre). Winds: ``wind1``
over ``wind1_window`` and ``wind2`` over ``wind2_window`` [N, s], world axes (x forward, y left).

Metrics: ``fell_without_control`` / ``fell_with_control``, the fraction of trials in which the
robot fell (torso tilt > 0.5 rad); ``fall_time_without_s``, the mean fall time of the trials that
fell without control (``None`` if none fell); ``max_cop_error_with_cm``, the largest distance of
the measured CoP from its reference with control [cm], over the trials. The states at
``snapshot_times`` of the first trial with control are rendered off-screen (Fig. 6.11) where
MuJoCo can create an OpenGL context. With ``video``, both runs of every trial are sampled at
``video_fps`` frames per second; ``ch6_surfboard.gif`` shows them side by side for the first
trial in which the robot fell without control (the first trial if none fell).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ocskills.core.seeding import make_rng
from ocskills.experiments.ch06_synergies.common import SYNERGY_SCHEMA, hoap2_synergies
from ocskills.experiments.ch06_synergies.surfboard_figures import surfboard_figures
from ocskills.experiments.ch06_synergies.video import VIDEO_SCHEMA, frame_times, video_record
from ocskills.experiments.framework.experiment import Experiment
from ocskills.experiments.framework.registry import register
from ocskills.experiments.framework.results import trial_mean
from ocskills.experiments.framework.schema import ListOf, Number, Schema
from ocskills.movement.synergies.kinematic import BalanceRun, Gains, run_balance, synergy_twin
from ocskills.sim.surfboard import Surfboard, Wind, tilt_quaternion, tilt_trajectory

_VEC3 = ListOf(Number(-100.0, 100.0), 3, 3)
_WINDOW = ListOf(Number(0.0, 3600.0), 2, 2)
SCHEMA: Schema = {
    **SYNERGY_SCHEMA,
    "duration": Number(positive=True, maximum=600.0),
    "tilt_amplitude": Number(0.0, 0.5),
    "tilt_durations": ListOf(Number(positive=True, maximum=60.0), 2, 2),
    "tilt_pole": Number(0.0, 0.9999),
    "wind1": _VEC3, "wind1_window": _WINDOW,
    "wind2": _VEC3, "wind2_window": _WINDOW,
    "kp": Number(0.0, 1e4), "kd": Number(0.0, 1e3),
    "cop_filter": Number(0.0, 10.0),
    "sim_dt": Number(positive=True, maximum=0.01),
    "control_dt": Number(positive=True, maximum=0.1),
    "trace_every": Number(positive=True, maximum=1000),
    "snapshot_times": ListOf(Number(0.0, 600.0), 0, 8),
    **VIDEO_SCHEMA,
}
CM = 100.0


def _trace(run: BalanceRun, every: int) -> dict[str, Any]:
    return {"t": run.t[::every].tolist(), "cop": run.cop[::every].tolist(),
            "s": run.s[::every].tolist(), "fall_time": run.fall_time}


def run_trial(config: Mapping[str, Any], trial_index: int, seed: int) -> dict[str, Any]:
    """Without and with balance control on the same platform motion and winds."""
    setup, syn = hoap2_synergies(config)
    dt, control_dt = float(config["sim_dt"]), float(config["control_dt"])
    duration = float(config["duration"])
    steps = int(round(duration / dt)) + 1
    tilts = tilt_trajectory(make_rng(seed), steps, dt, float(config["tilt_amplitude"]),
                            (float(config["tilt_durations"][0]),
                             float(config["tilt_durations"][1])),
                            float(config["tilt_pole"]))
    winds = [Wind((float(f[0]), float(f[1]), float(f[2])), float(w[0]), float(w[1]))
             for f, w in ((config["wind1"], config["wind1_window"]),
                          (config["wind2"], config["wind2_window"]))]
    twin = synergy_twin(setup, dt, platform=True)
    every = int(config["trace_every"])
    runs = {}
    for name, gains in (("without", None),
                        ("with", Gains(float(config["kp"]), float(config["kd"])))):
        runs[name] = run_balance(twin, setup, syn, duration, gains=gains, control_dt=control_dt,
                                 perturb=Surfboard(twin, tilts, winds),
                                 cop_filter=float(config["cop_filter"]))
    with_error = np.linalg.norm(runs["with"].cop - runs["with"].reference, axis=1)
    shots = [min(int(round(float(t) / control_dt)), runs["with"].t.size - 1)
             for t in config["snapshot_times"]]
    stride = max(1, int(round(control_dt / dt))) * every
    record: dict[str, Any] = {
        "without": _trace(runs["without"], every), "with": _trace(runs["with"], every),
        "tilts_t": (np.arange(0, steps, stride) * dt).tolist(),
        "tilts": tilts[::stride].tolist(),
        "winds": [list(w) for w in winds], "half_cm": (setup.polygon.half * CM).tolist(),
        "mean_cop_error_with_cm": float(np.mean(with_error) * CM),
        "snapshots": {"t": runs["with"].t[shots].tolist(),
                      "qpos": runs["with"].qpos[shots].tolist(),
                      "platform_quat": [tilt_quaternion(tilts[int(round(k * control_dt / dt))])
                                        .tolist() for k in shots]},
        "metrics": {
            "fell_without_control": float(runs["without"].fell),
            "fell_with_control": float(runs["with"].fell),
            "fall_time_without_s": runs["without"].fall_time,
            "max_cop_error_with_cm": float(np.max(with_error) * CM),
        },
    }
    if config["video"]:
        fps = float(config["video_fps"])
        record["video"] = {**video_record(runs, duration, fps), "platform_quat": [
            tilt_quaternion(tilts[min(int(round(t / dt)), steps - 1)]).tolist()
            for t in frame_times(duration, fps)]}
    return record


def aggregate(records: Sequence[Mapping[str, Any]], config: Mapping[str, Any]) -> dict[str, Any]:
    """Fractions of falls, the mean fall time, the largest CoP error (module docstring)."""
    return {
        "fell_without_control": trial_mean(records, "fell_without_control"),
        "fell_with_control": trial_mean(records, "fell_with_control"),
        "fall_time_without_s": trial_mean(records, "fall_time_without_s"),
        "max_cop_error_with_cm": float(max(r["metrics"]["max_cop_error_with_cm"]
                                           for r in records)),
    }


_SIZES = {
    "backend": "placo", "tilt_amplitude": 0.2, "tilt_durations": [1.0, 4.0],
    "tilt_pole": 0.997, "wind1": [0.0, 5.0, 0.0], "wind2": [5.0, -5.0, 0.0],
    "kp": 50.0, "kd": 0.0, "cop_filter": 0.2, "sim_dt": 0.002, "control_dt": 0.008,
    "trace_every": 5, "video": False, "video_fps": 10.0,
}
#: Snapshot times [s] of Fig. 6.11 (before, in W1, between, in W2) at the thesis' timing.
_SHOTS = [2.0, 7.5, 12.5, 17.5]
register(
    Experiment(
        name="ch6-surfboard",
        description="HOAP-2 on a tilting platform with winds, with and without the synergy "
                    "balance loops (Figs. 6.10, 6.11)",
        budgets={
            "smoke": {"trials": 1, "intervals": 20, "duration": 6.0, "wind1_window": [1.0, 3.0],
                      "wind2_window": [4.0, 6.0], **_SIZES, "tilt_amplitude": 0.25,
                      "snapshot_times": [0.5, 2.0, 3.5, 5.0]},
            "default": {"trials": 3, "intervals": 80, "duration": 25.0,
                        "wind1_window": [5.0, 10.0], "wind2_window": [15.0, 20.0], **_SIZES,
                        "snapshot_times": _SHOTS, "video": True},
            "paper": {"trials": 10, "intervals": 80, "duration": 30.0,
                      "wind1_window": [5.0, 10.0], "wind2_window": [15.0, 20.0], **_SIZES,
                      "snapshot_times": _SHOTS, "video": True},
        },
        run_trial=run_trial,
        aggregate=aggregate,
        make_figures=surfboard_figures,
        schema=SCHEMA,
        reference={
            "fell_without_control": 1.0,
            "fell_with_control": 0.0,
            "fall_time_without_s": 16.0,
            "max_cop_error_with_cm": "small, peaks at the wind onsets (Fig. 6.10e, f)",
        },
        thesis_location="ch. 6.4.1 (Figs. 6.10, 6.11)",
    )
)
