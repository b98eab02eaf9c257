"""``ch6-robustness``: scaled robots and a K_P / K_D grid, the synergies kept (Figs. 6.15, 6.16).

Thesis Sec. 6.4.3. Trials ``0 .. G-1`` (one per ``gain_settings`` entry ``[K_P, K_D]``): the
figure-eight CoP tracking task with a weight in the hands on robots whose lengths are multiplied
by each of ``length_factors`` and whose masses by ``length_factor ** mass_exponent``
(:func:`~ocskills.robots.hoap2.hoap2`), with the synergies of the original robot (built once,
kept constant). The reference is :func:`~ocskills.movement.synergies.kinematic.references.
figure_eight` with amplitudes ``eight_amplitude`` times the scaled polygon's half extents, one
lap per ``eight_period`` seconds, for ``eight_duration`` seconds; both hands carry
``hand_load`` kg (times the mass factor; MuJoCo only) and the arms raise it forward and back
along the keyframes ``arm_times`` / ``arm_pitch`` (shoulder pitch [rad]); CoP filter
``eight_cop_filter``. With ``scale_servos`` the servo stiffness and torque scale with the
gravity torques (mass factor times length factor), the armature with the inertias (mass factor
times its square) and the damping with their geometric mean.
Trials ``G ..``: one per ``grid_kp`` value, the single-support kick task with the SS-KS
(:mod:`~ocskills.experiments.ch06_synergies.kick_task`) for every ``grid_kd``.

Metrics: ``length_range_kp{K_P}_min`` and ``_max`` per gain setting (``kp80``, ``kp50``,
``kp20`` at the thesis' settings): the smallest and largest factor of the contiguous run of
successful factors (the robot stood) around the factor closest to 1 (``None`` if that one
failed); ``gain_region_decades_kp`` / ``_kd``: ``log10(max / min)`` of the K_P (K_D) values of
the grid with at least one successful pair (``None`` without any).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ocskills.core.exceptions import ConfigError
from ocskills.core.shapes import FloatArray
from ocskills.experiments.ch06_synergies.common import SYNERGY_SCHEMA, hoap2_synergies
from ocskills.experiments.ch06_synergies.kick_task import KICK, KICK_SCHEMA, kick_task, run_kick
from ocskills.experiments.ch06_synergies.robustness_figures import robustness_figures
from ocskills.experiments.framework.experiment import Experiment
from ocskills.experiments.framework.registry import register
from ocskills.experiments.framework.schema import Count, Flag, ListOf, Number, Schema
from ocskills.movement.synergies.kinematic import (
    Gains,
    JointMotion,
    KinematicSynergies,
    initial_posture,
    run_balance,
    synergy_twin,
)
from ocskills.movement.synergies.kinematic.closed_loop import ARMATURE, SERVO_KP, SERVO_KV
from ocskills.movement.synergies.kinematic.references import figure_eight
from ocskills.robots.hoap2 import SYNERGY_POSTURE, hoap2

_GAINS = ListOf(Number(0.0, 1e4), 2, 2)
SCHEMA: Schema = {
    **SYNERGY_SCHEMA,
    **KICK_SCHEMA,
    "length_factors": ListOf(Number(0.1, 10.0), 1, 200),
    "mass_exponent": Number(0.0, 5.0),
    "scale_servos": Flag(),
    "gain_settings": ListOf(_GAINS, 1, 10),
    "eight_amplitude": ListOf(Number(0.0, 1.0), 2, 2),
    "eight_period": Number(positive=True, maximum=600.0),
    "eight_duration": Number(positive=True, maximum=600.0),
    "eight_cop_filter": Number(0.0, 10.0),
    "hand_load": Number(0.0, 10.0),
    "arm_times": ListOf(Number(0.0, 600.0), 1, 64),
    "arm_pitch": ListOf(Number(-3.2, 3.2), 1, 64),
    "grid_kp": ListOf(Number(positive=True, maximum=1e5), 1, 50),
    "grid_kd": ListOf(Number(positive=True, maximum=1e4), 1, 50),
    "trace_every": Count(1, 1000),
}
CM = 100.0
HANDS = ("left_hand_tip", "right_hand_tip")


def check_config(config: Mapping[str, Any]) -> None:
    """One trial per gain setting and one per ``grid_kp`` value."""
    expected = len(config["gain_settings"]) + len(config["grid_kp"])
    if int(config["trials"]) != expected:
        raise ConfigError(f"ch6-robustness runs {expected} trials (one per gain setting and "
                          f"one per grid_kp value), got trials = {config['trials']}")


def metric_names(config: Mapping[str, Any]) -> list[str]:
    """``length_range_kp{K_P}_min`` / ``_max`` per gain setting."""
    return [f"length_range_kp{float(kp):g}_{end}" for kp, _ in config["gain_settings"]
            for end in ("min", "max")]


def _eight_run(config: Mapping[str, Any], factor: float, gains: Gains,
               synergies: KinematicSynergies) -> dict[str, Any]:
    """The figure-eight task on the robot scaled by ``factor`` (see the module docstring)."""
    mass = factor ** float(config["mass_exponent"])
    setup = initial_posture(hoap2(factor, mass), SYNERGY_POSTURE)
    torque, inertia = (mass * factor, mass * factor ** 2) if config["scale_servos"] else (1, 1)
    load = float(config["hand_load"]) * mass
    twin = synergy_twin(setup, float(config["sim_dt"]), servo_kp=SERVO_KP * torque,
                        servo_kv=SERVO_KV * math.sqrt(torque * inertia),
                        armature=ARMATURE * inertia,
                        loads={hand: load for hand in HANDS} if load > 0 else None)
    half = setup.polygon.half
    amplitude = np.array([float(a) for a in config["eight_amplitude"]]) * half
    period = float(config["eight_period"])
    pitch = [float(v) for v in config["arm_pitch"]]
    arms = JointMotion(setup.spec.joint_names, {}, [float(t) for t in config["arm_times"]],
                       {f"{side}_shoulder_pitch": pitch for side in ("left", "right")})

    def reference(t: float) -> FloatArray:
        return figure_eight(t / period, amplitude)

    run = run_balance(twin, setup, synergies, float(config["eight_duration"]), gains=gains,
                      reference=reference, control_dt=float(config["control_dt"]),
                      motion=arms, cop_filter=float(config["eight_cop_filter"]))
    error = run.reference - run.cop
    every = int(config["trace_every"])
    return {"stood": not run.fell, "fall_time": run.fall_time,
            "mse_x_cm2": float(np.mean(error[:, 0] ** 2) * CM ** 2),
            "q_init_change_rad": float(np.max(np.abs(setup.q_init - synergies.q_init))),
            "trace": {"t": run.t[::every].tolist(), "cop": run.cop[::every].tolist(),
                      "reference": run.reference[::every].tolist()}}


def run_trial(config: Mapping[str, Any], trial_index: int, seed: int) -> dict[str, Any]:
    """A length sweep (trials < G) or a row of the gain grid (deterministic)."""
    settings = config["gain_settings"]
    if trial_index < len(settings):
        kp, kd = (float(v) for v in settings[trial_index])
        _, synergies = hoap2_synergies(config)
        factors = [float(f) for f in config["length_factors"]]
        runs = [_eight_run(config, f, Gains(kp, kd), synergies) for f in factors]
        unit = int(np.argmin(np.abs(np.array(factors) - 1.0)))
        for i, run in enumerate(runs):
            if i != unit:
                del run["trace"]
        return {"kind": "lengths", "kp": kp, "kd": kd, "factors": factors, "runs": runs,
                "metrics": {}}
    kp = float(config["grid_kp"][trial_index - len(settings)])
    task = kick_task(config)
    kds = [float(v) for v in config["grid_kd"]]
    kicks = [run_kick(task, "ss", Gains(kp, kd), config) for kd in kds]
    return {"kind": "gains", "kp": kp, "kd": kds, "stood": [not r.fell for r in kicks],
            "fall_time": [r.fall_time for r in kicks], "metrics": {}}


def length_range(factors: Sequence[float], stood: Sequence[bool]) -> tuple[float | None,
                                                                           float | None]:
    """``(min, max)`` of the contiguous successful factors around the one closest to 1."""
    order = np.argsort(factors)
    f = np.asarray(factors, dtype=float)[order]
    ok = np.asarray(stood, dtype=bool)[order]
    i = int(np.argmin(np.abs(f - 1.0)))
    if not ok[i]:
        return None, None
    lo = hi = i
    while lo > 0 and ok[lo - 1]:
        lo -= 1
    while hi < f.size - 1 and ok[hi + 1]:
        hi += 1
    return float(f[lo]), float(f[hi])


def _decades(values: Sequence[float]) -> float | None:
    return float(np.log10(max(values) / min(values))) if values else None


def aggregate(records: Sequence[Mapping[str, Any]], config: Mapping[str, Any]) -> dict[str, Any]:
    """Length ranges per gain setting and the decades of the successful gain region."""
    out: dict[str, Any] = {}
    for rec in records:
        if rec["kind"] == "lengths":
            lo, hi = length_range(rec["factors"], [r["stood"] for r in rec["runs"]])
            out[f"length_range_kp{rec['kp']:g}_min"] = lo
            out[f"length_range_kp{rec['kp']:g}_max"] = hi
    grid = [rec for rec in records if rec["kind"] == "gains"]
    kps = [rec["kp"] for rec in grid if any(rec["stood"])]
    kds = sorted({kd for rec in grid for kd, ok in zip(rec["kd"], rec["stood"], strict=True)
                  if ok})
    out["gain_region_decades_kp"] = _decades(kps)
    out["gain_region_decades_kd"] = _decades(kds)
    return out


_EIGHT = {
    "gain_settings": [[80.0, 0.1], [50.0, 0.0], [20.0, 0.0]], "mass_exponent": 3.0,
    "scale_servos": True, "eight_amplitude": [0.5, 0.5], "eight_period": 10.0,
    "eight_cop_filter": 0.4, "hand_load": 0.25,
    "arm_times": [0.0, 3.0, 6.0, 12.0, 15.0], "arm_pitch": [0.0, 0.0, -0.8, -0.8, 0.0],
}
_KICK_SIZES = {**KICK, "cop_filter": 0.4, "sim_dt": 0.002, "control_dt": 0.008}
_GRID_KP = [float(v) for v in np.round(np.logspace(0.0, 3.0, 7), 6)]
_GRID_KD = [float(v) for v in np.round(np.logspace(-3.0, 1.0, 5), 6)]
register(
    Experiment(
        name="ch6-robustness",
        description="HOAP-2 scaled 0.5-2.5 (masses with the lengths) tracking a figure eight "
                    "with a weight, and a K_P / K_D grid on the kick (Figs. 6.15, 6.16)",
        budgets={
            "smoke": {"trials": 5, "intervals": 20, "backend": "placo", **_EIGHT,
                      "length_factors": [1.0, 2.0], "eight_duration": 4.0,
                      "arm_times": [0.0, 1.0, 2.5], "arm_pitch": [0.0, -0.8, 0.0],
                      **_KICK_SIZES, "duration": 8.0, "grid_kp": [1.0, 50.0],
                      "grid_kd": [0.01], "trace_every": 5},
            "default": {"trials": 10, "intervals": 80, "backend": "placo", **_EIGHT,
                        "length_factors": [round(0.5 + 0.1 * i, 2) for i in range(21)],
                        "eight_duration": 20.0, **_KICK_SIZES, "duration": 12.0,
                        "grid_kp": _GRID_KP, "grid_kd": _GRID_KD, "trace_every": 5},
            "paper": {"trials": 16, "intervals": 80, "backend": "placo", **_EIGHT,
                      "length_factors": [round(0.5 + 0.05 * i, 2) for i in range(41)],
                      "eight_duration": 30.0, **_KICK_SIZES, "duration": 14.0,
                      "grid_kp": [float(v) for v in np.round(np.logspace(0.0, 3.0, 13), 6)],
                      "grid_kd": [float(v) for v in np.round(np.logspace(-3.0, 1.0, 9), 6)],
                      "trace_every": 5},
        },
        run_trial=run_trial,
        aggregate=aggregate,
        make_figures=robustness_figures,
        schema=SCHEMA,
        check_config=check_config,
        reference={
            "length_range_kp80_min": 0.85, "length_range_kp80_max": 1.1,
            "length_range_kp50_min": 0.85, "length_range_kp50_max": 1.45,
            "length_range_kp20_min": 0.7, "length_range_kp20_max": 2.25,
            "gain_region_decades_kp": "about 2", "gain_region_decades_kd": "about 2",
        },
        thesis_location="ch. 6.4.3 (Figs. 6.15, 6.16)",
    )
)
