"""``ch6-single-support``: the kick on the left foot with DS-KS, SS-KS and without control.

Thesis Sec. 6.4.2 (Figs. 6.12-6.14). One deterministic trial builds the task of
:mod:`~ocskills.experiments.ch06_synergies.kick_task` (the weight shift to the left sole, the
SS-KS) and runs the kick three times: with the double-support synergies on the left leg
(DS-KS), with the single-support synergies (SS-KS), both with the PD loops of eq. (6.7)
(``kp``, ``kd``, CoP filter ``cop_filter``), and without control.

Metrics: ``fell_ds_ks``, ``fell_ss_ks``, ``fell_without_control`` (1 if the robot fell, else 0;
the mean over trials) and ``fall_time_without_s`` (the fall time without control, ``None`` if
it stood). The states at ``snapshot_times`` of the SS-KS run are rendered off-screen (Fig. 6.13)
where MuJoCo can create an OpenGL context. With ``video``, the three runs are sampled at
``video_fps`` frames per second and rendered side by side into ``ch6_single_support.gif``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ocskills.experiments.ch06_synergies.common import SYNERGY_SCHEMA
from ocskills.experiments.ch06_synergies.kick_task import (
    KICK,
    KICK_SCHEMA,
    KICKED,
    MODES,
    kick_task,
    run_kick,
)
from ocskills.experiments.ch06_synergies.single_support_figures import single_support_figures
from ocskills.experiments.ch06_synergies.video import VIDEO_SCHEMA, video_record
from ocskills.experiments.framework.experiment import Experiment
from ocskills.experiments.framework.registry import register
from ocskills.experiments.framework.results import trial_mean
from ocskills.experiments.framework.schema import Count, ListOf, Number, Schema
from ocskills.movement.synergies.kinematic import Gains

SCHEMA: Schema = {
    **SYNERGY_SCHEMA,
    **KICK_SCHEMA,
    "kp": Number(0.0, 1e4), "kd": Number(0.0, 1e3),
    "trace_every": Count(1, 1000),
    "snapshot_times": ListOf(Number(0.0, 600.0), 0, 16),
    **VIDEO_SCHEMA,
}
CM = 100.0
#: Metric names of the three runs.
FELL = {"ds": "fell_ds_ks", "ss": "fell_ss_ks", "none": "fell_without_control"}


def run_trial(config: Mapping[str, Any], trial_index: int, seed: int) -> dict[str, Any]:
    """The kick with DS-KS, SS-KS and without control (deterministic: ``seed`` unused)."""
    task = kick_task(config)
    gains = Gains(float(config["kp"]), float(config["kd"]))
    every = int(config["trace_every"])
    runs = {mode: run_kick(task, mode, gains, config) for mode in MODES}
    record: dict[str, Any] = {}
    for mode, run in runs.items():
        record[mode] = {"t": run.t[::every].tolist(),
                        "error": (run.reference - run.cop)[::every].tolist(),
                        "s": run.s[::every].tolist(), "fall_time": run.fall_time,
                        "max_error_cm": (np.max(np.abs(run.reference - run.cop), axis=0)
                                         * CM).tolist()}
    control_dt = float(config["control_dt"])
    t = np.arange(0.0, float(config["duration"]), control_dt * every)
    ss = runs["ss"]
    shots = [min(int(round(float(s) / control_dt)), ss.t.size - 1)
             for s in config["snapshot_times"]]
    record.update({
        "s0_ds": task.s0.tolist(),
        "half_cm": {"ds": (task.ds_setup.polygon.half * CM).tolist(),
                    "ss": (task.ss_setup.polygon.half * CM).tolist()},
        "ss_limits": task.ss.s_limits.tolist(),
        "kick": {"t": t.tolist(), "joints": list(KICKED),
                 "angles": task.motion.angles(t).tolist()},
        "snapshots": {"t": ss.t[shots].tolist(), "qpos": ss.qpos[shots].tolist()},
        "metrics": {
            **{FELL[mode]: float(run.fell) for mode, run in runs.items()},
            "fall_time_without_s": runs["none"].fall_time,
        },
    })
    if config["video"]:
        record["video"] = video_record(runs, float(config["duration"]), float(config["video_fps"]))
    return record


def aggregate(records: Sequence[Mapping[str, Any]], config: Mapping[str, Any]) -> dict[str, Any]:
    """Fractions of falls per run and the mean fall time without control."""
    keys = (*FELL.values(), "fall_time_without_s")
    return {key: trial_mean(records, key) for key in keys}


_SIZES = {
    "backend": "placo", **KICK, "kp": 50.0, "kd": 0.0, "cop_filter": 0.4, "sim_dt": 0.002,
    "control_dt": 0.008, "trace_every": 5, "video": False, "video_fps": 20.0,
}
#: Fig. 6.13: every second from the 2nd to the 12th.
_SHOTS = [float(t) for t in range(2, 13)]
register(
    Experiment(
        name="ch6-single-support",
        description="HOAP-2 on the left foot kicking, balanced by DS-KS, by SS-KS and not at "
                    "all (Figs. 6.12-6.14)",
        budgets={
            "smoke": {"trials": 1, "intervals": 20, **_SIZES, "duration": 8.0,
                      "snapshot_times": [2.0, 5.0, 6.8, 8.5]},
            "default": {"trials": 1, "intervals": 80, **_SIZES, "duration": 14.0,
                        "snapshot_times": _SHOTS, "video": True},
            "paper": {"trials": 1, "intervals": 80, **_SIZES, "duration": 14.0,
                      "snapshot_times": _SHOTS, "video": True},
        },
        run_trial=run_trial,
        aggregate=aggregate,
        make_figures=single_support_figures,
        schema=SCHEMA,
        reference={
            "fell_ds_ks": 0.0,
            "fell_ss_ks": 0.0,
            "fell_without_control": 1.0,
            "fall_time_without_s": 7.5,
        },
        thesis_location="ch. 6.4.2 (Figs. 6.12-6.14)",
    )
)
