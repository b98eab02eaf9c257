"""Open-loop rollouts of a MuJoCo model: one sequence step by step, or many at once.

The state is ``x = [q, qd]`` (2n,) and the control ``u`` (n_u,) are the motor torques [Nm].
A rollout of ``T`` controls returns the ``T + 1`` states ``x_0, ..., x_T``.
Batches go through ``mujoco.rollout`` (imported explicitly: it is a submodule that
``import mujoco`` does not load), which runs the same ``mj_step`` as the loop.
"""

from __future__ import annotations

import mujoco
import mujoco.rollout
import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import DivergenceError, ShapeError
from ocskills.core.shapes import FloatArray, check_array

_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
)


def warning_counts(data: mujoco.MjData) -> tuple[int, ...]:
    """Counts of MuJoCo's instability warnings (bad qacc / qpos / qvel) so far."""
    return tuple(int(data.warning[w].number) for w in _WARNINGS)


def check_step(data: mujoco.MjData, before: tuple[int, ...], step: int) -> None:
    """Raise :class:`DivergenceError` if the last ``mj_step`` diverged.

    MuJoCo resets the data and counts a warning when the accelerations become non-finite or
    huge; this checks the counters against ``before`` and the state for non-finite entries.
    """
    after = warning_counts(data)
    if after != before:
        names = [w.name for w, a, b in zip(_WARNINGS, after, before, strict=True) if a != b]
        raise DivergenceError(
            f"MuJoCo simulation diverged at step {step} ({', '.join(names)}: the state became "
            "unstable and MuJoCo reset it); use a smaller dt or smaller controls"
        )
    if not (np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
            and np.all(np.isfinite(data.qacc))):
        raise DivergenceError(f"MuJoCo state became non-finite at step {step}")


def sensor_readings(model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, FloatArray]:
    """Every sensor's reading at the state of ``data`` (after ``mj_forward``), by sensor name."""
    mujoco.mj_forward(model, data)
    out = {}
    for i in range(model.nsensor):
        sensor = model.sensor(i)
        adr, dim = int(sensor.adr[0]), int(sensor.dim[0])
        out[sensor.name] = np.array(data.sensordata[adr: adr + dim])
    return out


def set_state(model: mujoco.MjModel, data: mujoco.MjData, x: FloatArray) -> None:
    """Reset ``data`` to ``x = [q, qd]`` (time 0, no controls, no applied forces)."""
    mujoco.mj_resetData(model, data)
    data.qpos[:] = x[: model.nq]
    data.qvel[:] = x[model.nq:]


def rollout_loop(
    model: mujoco.MjModel, data: mujoco.MjData, x0: ArrayLike, controls: ArrayLike
) -> FloatArray:
    """Roll out ``controls`` (T, n_u) from ``x0`` (2n,) with one ``mj_step`` per control.

    Returns
    -------
    ndarray, shape (T + 1, 2n)
        States ``x_0 .. x_T``.

    Raises
    ------
    DivergenceError
        Naming the first step whose state became unstable.
    """
    n = model.nv
    x = check_array("x0", x0, (2 * n,))
    u = check_array("U", controls, (None, model.nu))
    set_state(model, data, x)
    out = np.empty((u.shape[0] + 1, 2 * n))
    out[0] = x
    for t in range(u.shape[0]):
        before = warning_counts(data)
        data.ctrl[:] = u[t]
        mujoco.mj_step(model, data)
        check_step(data, before, t)
        out[t + 1, :n] = data.qpos
        out[t + 1, n:] = data.qvel
    return out


def full_physics_states(model: mujoco.MjModel, data: mujoco.MjData, x0: FloatArray) -> FloatArray:
    """MuJoCo ``mjSTATE_FULLPHYSICS`` vectors (B, nstate) for states ``x0`` (B, 2n)."""
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    out = np.empty((x0.shape[0], mujoco.mj_stateSize(model, spec)))
    for b, x in enumerate(x0):
        set_state(model, data, x)
        mujoco.mj_getState(model, data, out[b], spec)
    return out


def batch_rollout(
    model: mujoco.MjModel,
    data: mujoco.MjData | list[mujoco.MjData],
    x0: ArrayLike,
    controls: ArrayLike,
) -> FloatArray:
    """Roll out many open-loop sequences with ``mujoco.rollout.rollout``.

    Parameters
    ----------
    x0 : array_like, shape (B, 2n) or (2n,)
        Initial states (one is broadcast to every sequence).
    controls : array_like, shape (B, T, n_u) or (T, n_u)
        Control sequences (one is broadcast to every initial state).
    data : MjData or list of MjData
        One per thread (a list of ``k`` runs the batch on ``k`` threads).

    Returns
    -------
    ndarray, shape (B, T + 1, 2n)
        States ``x_0 .. x_T`` of every rollout; equal to :func:`rollout_loop` per sequence.

    Raises
    ------
    DivergenceError
        If a rollout became unstable (MuJoCo's warning counters or non-finite states).
    """
    n = model.nv
    x = check_array("x0", x0)
    u = check_array("U", controls)
    x = x[None] if x.ndim == 1 else x
    u = u[None] if u.ndim == 2 else u
    x = check_array("x0", x, (None, 2 * n))
    u = check_array("U", u, (None, None, model.nu))
    batch = max(x.shape[0], u.shape[0])
    for name, arr in (("x0", x), ("U", u)):
        if arr.shape[0] not in (1, batch):
            raise ShapeError(name, (batch, *arr.shape[1:]), arr.shape)
    datas = data if isinstance(data, list) else [data]
    init = full_physics_states(model, datas[0], x)
    befores = [warning_counts(d) for d in datas]
    if u.shape[1] == 0:
        states = np.empty((batch, 0, init.shape[1]))
    else:
        states, _ = mujoco.rollout.rollout(
            model, datas if len(datas) > 1 else datas[0], init, u, nstep=u.shape[1]
        )
    for d, before in zip(datas, befores, strict=True):
        if warning_counts(d) != before:
            raise DivergenceError("a batched MuJoCo rollout diverged (instability warning)")
    n_time = mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_TIME)
    qpos = states[:, :, n_time: n_time + model.nq]
    qvel = states[:, :, n_time + model.nq: n_time + model.nq + n]
    out = np.empty((batch, u.shape[1] + 1, 2 * n))
    out[:, 0] = np.broadcast_to(x, (batch, 2 * n))
    out[:, 1:, :n] = qpos
    out[:, 1:, n:] = qvel
    bad = ~np.all(np.isfinite(out), axis=2)
    if np.any(bad):
        b, t = np.argwhere(bad)[0]
        raise DivergenceError(f"batched rollout {b} became non-finite at step {t - 1}")
    return out

