"""``ch6-vs-jpi``: the synergies against an online Jacobian pseudo-inverse controller.

Thesis Sec. 6.4.4 (Fig. 6.17). The CoP follows a rounded rectangle centred at the polygon's
centre (:func:`~ocskills.movement.synergies.kinematic.references.rounded_rectangle`, half sides
``size`` times the polygon's half extents, corner radius ``corner_radius`` times the smaller
half side). Trial 0 grows the size linearly, ``size = size_start min(1, t / size_ramp) +
size_rate t``, at one lap per ``size_period`` seconds (a corner every quarter lap, so the size
limit is resolved to ``size_rate size_period / 4``, the record's ``limit_resolution``); trial 1
keeps the size at ``speed_size`` (reached over ``speed_ramp`` seconds) and raises the lap
frequency linearly, ``f = speed_f0 + speed_rate t`` [laps/s]. Each
trial runs both controllers with the same PD gains and CoP filter: the synergies (tables of
``backend``) and the online JPI loop (:class:`~ocskills.movement.synergies.kinematic.
online_jpi.OnlineJpiController` with ``online_backend``, ``iterations`` step pairs per control
step). The limit of a run is the size (trial 0) or the lap frequency (trial 1) at its fall
(``None`` if it stood to the end).

Metrics: ``size_limit_rel_diff`` and ``speed_limit_rel_diff``, ``|KS - JPI| / JPI`` of the
limits (``None`` unless both fell); ``online_speedup``, the online JPI's mean CPU time per
control step over the synergies' one, measured in the same trial (the mean over the trials).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ocskills.core.exceptions import ConfigError
from ocskills.core.shapes import FloatArray
from ocskills.experiments.ch06_synergies.common import SYNERGY_SCHEMA, hoap2_synergies
from ocskills.experiments.ch06_synergies.vs_jpi_figures import vs_jpi_figures
from ocskills.experiments.framework.experiment import Experiment
from ocskills.experiments.framework.registry import register
from ocskills.experiments.framework.schema import Choice, Count, Number, Schema
from ocskills.movement.synergies.kinematic import (
    BACKENDS,
    Gains,
    make_backend,
    run_balance,
    synergy_twin,
)
from ocskills.movement.synergies.kinematic.online_jpi import OnlineJpiController
from ocskills.movement.synergies.kinematic.references import rounded_rectangle

SCHEMA: Schema = {
    **SYNERGY_SCHEMA,
    "online_backend": Choice(BACKENDS, kind="synergy backend"),
    "iterations": Count(1, 100),
    "kp": Number(0.0, 1e4), "kd": Number(0.0, 1e3),
    "cop_filter": Number(0.0, 10.0),
    "sim_dt": Number(positive=True, maximum=0.01),
    "control_dt": Number(positive=True, maximum=0.1),
    "duration": Number(positive=True, maximum=600.0),
    "corner_radius": Number(0.0, 1.0),
    "size_start": Number(0.0, 2.0),
    "size_ramp": Number(positive=True, maximum=100.0),
    "size_rate": Number(positive=True, maximum=10.0),
    "size_period": Number(positive=True, maximum=100.0),
    "speed_size": Number(positive=True, maximum=2.0),
    "speed_ramp": Number(positive=True, maximum=100.0),
    "speed_f0": Number(0.0, 10.0),
    "speed_rate": Number(positive=True, maximum=10.0),
    "trace_every": Count(1, 1000),
}
#: The two trials: which quantity grows.
KINDS = ("size", "speed")
CM = 100.0


def check_config(config: Mapping[str, Any]) -> None:
    """Two trials, one per grown quantity."""
    if int(config["trials"]) != len(KINDS):
        raise ConfigError(f"ch6-vs-jpi runs {len(KINDS)} trials (size, speed), got "
                          f"trials = {config['trials']}")


def size_and_frequency(kind: str, t: FloatArray, config: Mapping[str, Any]
                       ) -> tuple[FloatArray, FloatArray]:
    """Size (fraction of the half extents) and lap phase [laps] at times ``t`` (T,) [s]."""
    if kind == "size":
        return grown_size(t, config), t / float(config["size_period"])
    f0, rate = float(config["speed_f0"]), float(config["speed_rate"])
    size = float(config["speed_size"]) * np.minimum(1.0, t / float(config["speed_ramp"]))
    return size, f0 * t + 0.5 * rate * t * t


def grown_size(t: FloatArray, config: Mapping[str, Any]) -> FloatArray:
    """Trial 0's size ``size_start min(1, t / size_ramp) + size_rate t`` at times ``t`` [s]."""
    ramp = np.minimum(1.0, np.asarray(t, dtype=float) / float(config["size_ramp"]))
    return float(config["size_start"]) * ramp + float(config["size_rate"]) * np.asarray(t)


def grown_quantity(kind: str, t: float, config: Mapping[str, Any]) -> float:
    """The size (``"size"``) or the lap frequency [laps/s] (``"speed"``) at time ``t`` [s]."""
    if kind == "size":
        return float(grown_size(np.array(t), config))
    return float(config["speed_f0"]) + float(config["speed_rate"]) * t


def run_trial(config: Mapping[str, Any], trial_index: int, seed: int) -> dict[str, Any]:
    """Both controllers on the growing trajectory of trial ``trial_index`` (0 size, 1 speed)."""
    kind = KINDS[trial_index]
    setup, syn = hoap2_synergies(config)
    half = setup.polygon.half
    corner = float(config["corner_radius"])

    def reference(t: float) -> FloatArray:
        size, phase = size_and_frequency(kind, np.array(t), config)
        return rounded_rectangle(phase, float(size) * half, corner * float(size) * half.min())

    gains = Gains(float(config["kp"]), float(config["kd"]))
    control_dt = float(config["control_dt"])
    twin = synergy_twin(setup, float(config["sim_dt"]))
    every = int(config["trace_every"])
    record: dict[str, Any] = {"kind": kind, "half_cm": (half * CM).tolist()}
    if kind == "size":
        record["limit_resolution"] = float(config["size_rate"]) * float(config["size_period"]) / 4
    per_step = {}
    limits: dict[str, float | None] = {}
    for name in ("ks", "jpi"):
        controller = None if name == "ks" else OnlineJpiController(
            setup, make_backend(setup, str(config["online_backend"])), gains, control_dt,
            syn.q_init, iterations=int(config["iterations"]))
        run = run_balance(twin, setup, syn, float(config["duration"]), gains=gains,
                          reference=reference, control_dt=control_dt, controller=controller,
                          cop_filter=float(config["cop_filter"]))
        per_step[name] = run.control_time / max(1, run.t.size)
        limit = None if run.fall_time is None else grown_quantity(kind, run.fall_time, config)
        limits[name] = limit
        record[name] = {"t": run.t[::every].tolist(), "cop": run.cop[::every].tolist(),
                        "reference": run.reference[::every].tolist(),
                        "fall_time": run.fall_time, "limit": limit,
                        "step_time_us": per_step[name] * 1e6}
    ks, jpi = limits["ks"], limits["jpi"]
    record["metrics"] = {
        f"{kind}_limit_rel_diff": None if ks is None or jpi is None else abs(ks - jpi) / jpi,
        "online_speedup": per_step["jpi"] / per_step["ks"],
    }
    return record


def aggregate(records: Sequence[Mapping[str, Any]], config: Mapping[str, Any]) -> dict[str, Any]:
    """The two relative differences and the mean speed-up (module docstring)."""
    by_kind = {r["kind"]: r["metrics"] for r in records}
    return {
        "size_limit_rel_diff": by_kind["size"]["size_limit_rel_diff"],
        "speed_limit_rel_diff": by_kind["speed"]["speed_limit_rel_diff"],
        "online_speedup": float(np.mean([r["metrics"]["online_speedup"] for r in records])),
    }


_SIZES = {
    "backend": "jpi", "online_backend": "jpi", "iterations": 1, "kp": 50.0, "kd": 0.0,
    "cop_filter": 0.2, "sim_dt": 0.002, "control_dt": 0.008, "corner_radius": 0.3,
    "speed_size": 0.6, "trace_every": 5,
}
register(
    Experiment(
        name="ch6-vs-jpi",
        description="HOAP-2 tracking growing rounded rectangles with the synergies and with an "
                    "online JPI loop: size and speed limits, compute time (Sec. 6.4.4)",
        budgets={
            "smoke": {"trials": 2, "intervals": 40, **_SIZES, "duration": 4.5,
                      "size_start": 0.0, "size_ramp": 1.0, "size_rate": 0.3,
                      "size_period": 2.0, "speed_ramp": 1.0, "speed_f0": 0.3,
                      "speed_rate": 0.25},
            # from size 0.6 (reached in 2 s) at 0.01 / s: a corner every 0.01 of size
            "default": {"trials": 2, "intervals": 80, **_SIZES, "duration": 40.0,
                        "size_start": 0.6, "size_ramp": 2.0, "size_rate": 0.01,
                        "size_period": 4.0, "speed_ramp": 2.0, "speed_f0": 0.1,
                        "speed_rate": 0.025},
            "paper": {"trials": 2, "intervals": 80, **_SIZES, "duration": 80.0,
                      "size_start": 0.6, "size_ramp": 2.0, "size_rate": 0.005,
                      "size_period": 4.0, "speed_ramp": 2.0, "speed_f0": 0.1,
                      "speed_rate": 0.0125},
        },
        run_trial=run_trial,
        aggregate=aggregate,
        make_figures=vs_jpi_figures,
        schema=SCHEMA,
        check_config=check_config,
        reference={
            "size_limit_rel_diff": "< 0.01",
            "speed_limit_rel_diff": "< 0.01",
            "online_speedup": 80.0,
        },
        thesis_location="ch. 6.4.4 (Fig. 6.17)",
    )
)
