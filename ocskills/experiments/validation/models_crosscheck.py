"""``models-crosscheck``: the three derivations of every robot agree (CasADi = Pinocchio = MuJoCo).

Every robot is described once (its :class:`~ocskills.robots.chain_spec.PlanarChainSpec` and
the URDF generated from it) and loaded three ways. For each built-in robot - trial 0 with the
nominal parameters, trial ``i > 0`` with random link lengths in [0.3, 1.5] m and masses in
[0.5, 50] kg - and for random states, this experiment compares between all pairs of models:

* the mass matrix ``M(q)`` and the bias forces ``b(q, qd)`` of ``M qdd + b = tau``,
* the forward dynamics ``qdd = M^-1 (tau - b)``,
* the center of mass ``c(q)`` and its Jacobian ``J_c(q) = dc/dq``,
* one semi-implicit Euler step of length ``dt`` (MuJoCo's ``Euler`` integrator).

The metrics are the largest absolute disagreements over all robots, states and model pairs.

The kinematic trees (:func:`~ocskills.robots.catalog.tree_robot_names`, floating base) are
compared between Pinocchio (free-flyer) and MuJoCo (free joint) at random configurations (base
position in [-1, 1]^3 m, a uniformly random orientation, joints inside their ranges): the mass
matrix and the CoM Jacobian in MuJoCo's velocity coordinates (``M_mj = T^T M_pin T``,
``J_mj = J_pin T``, :mod:`ocskills.robots.floating_base`), the CoM and the pose (4, 4) of every
frame; metrics ``tree_{quantity}_err`` and their maximum ``tree_max_err`` over the test trees
(``max_err`` covers the chains), and ``{name}_{quantity}_err``, ``{name}_max_err`` for each
humanoid of :data:`HUMANOIDS`. The thesis has no such numbers: this is the foundation every
reproduction stands on.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from itertools import combinations
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ocskills.core.exceptions import ConfigError
from ocskills.core.seeding import make_rng
from ocskills.experiments.framework.experiment import Experiment
from ocskills.experiments.framework.figures import new_figure, save_figure
from ocskills.experiments.framework.registry import register
from ocskills.experiments.framework.schema import Count, Schema
from ocskills.numeric.pinocchio_model import PinocchioModel
from ocskills.robots.catalog import (
    random_parameters,
    robot_names,
    robot_spec,
    tree_robot_names,
    tree_robot_spec,
)
from ocskills.robots.chain_spec import PlanarChainSpec
from ocskills.robots.floating_base import joint_permutation, pinocchio_from_mujoco_q, velocity_map
from ocskills.robots.tree_spec import TreeSpec
from ocskills.sim.tree_twin import TreeTwin
from ocskills.sim.twin import MujocoTwin
from ocskills.symbolic.model import SymbolicModel

if TYPE_CHECKING:
    from matplotlib.axes import Axes

#: Quantities compared, in the order of the metrics.
QUANTITIES = ("mass_matrix", "bias", "forward_dynamics", "com", "com_jacobian", "step")
#: Quantities compared on the kinematic trees (Pinocchio against MuJoCo).
TREE_QUANTITIES = ("mass_matrix", "com", "com_jacobian", "frame_pose")
#: Trees reported under their own metric names (``{name}_{quantity}_err``), not in ``tree_*``.
HUMANOIDS = ("hoap2",)
#: Time step of the compared integration step [s].
STEP_DT = 0.01


def random_state(
    spec: PlanarChainSpec, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Random ``(q, qd, tau)``: q strictly inside the joint ranges, tau within the torque limits."""
    lo, hi = spec.joint_limits
    lo = np.where(np.isfinite(lo), lo, -np.pi)
    hi = np.where(np.isfinite(hi), hi, np.pi)
    margin = 0.02 * (hi - lo)
    q = rng.uniform(lo + margin, hi - margin)
    qd = rng.normal(0.0, 1.0, size=spec.n_joints)
    u = rng.uniform(-1.0, 1.0, size=len(spec.actuated_joints)) * spec.torque_limits
    return q, qd, spec.actuation_matrix @ u


def _semi_implicit_step(
    qdd_fn: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
    q: np.ndarray,
    qd: np.ndarray,
    tau: np.ndarray,
) -> np.ndarray:
    qd_next = qd + STEP_DT * qdd_fn(q, qd, tau)
    return np.concatenate([q + STEP_DT * qd_next, qd_next])


def compare_robot(
    spec: PlanarChainSpec, rng: np.random.Generator, n_states: int
) -> dict[str, float]:
    """Largest pairwise disagreement of every quantity for one robot over ``n_states`` states."""
    sym = SymbolicModel.from_spec(spec)
    pino = PinocchioModel.from_spec(spec)
    twin = MujocoTwin.from_spec(spec, dt=STEP_DT, integrator="euler")
    step_sym = sym.discrete(STEP_DT, integrator="semi_implicit_euler")
    s_pinv = np.linalg.pinv(spec.actuation_matrix)  # u = S^+ tau for tau in range(S)
    errors = dict.fromkeys(QUANTITIES, 0.0)
    for _ in range(n_states):
        q, qd, tau = random_state(spec, rng)
        u = s_pinv @ tau
        x = np.concatenate([q, qd])
        values: dict[str, list[np.ndarray]] = {key: [] for key in QUANTITIES}
        for model in (sym, pino, twin):
            values["mass_matrix"].append(model.mass_matrix(q))
            values["bias"].append(model.bias(q, qd))
            values["forward_dynamics"].append(model.forward_dynamics(q, qd, tau))
            values["com"].append(model.com(q))
            values["com_jacobian"].append(model.com_jacobian(q))
        twin.set_state(x)
        values["step"] = [
            step_sym.step(x, u),
            _semi_implicit_step(pino.forward_dynamics, q, qd, tau),
            twin.step(u),
        ]
        for key, triple in values.items():
            for a, b in combinations(triple, 2):
                errors[key] = max(errors[key], float(np.max(np.abs(a - b))))
    return errors


def random_tree_qpos(spec: TreeSpec, rng: np.random.Generator) -> np.ndarray:
    """Random MuJoCo ``qpos``: base in [-1, 1]^3 m, uniform orientation, joints inside ranges.

    Continuous joints are drawn in [-pi, pi]; a fixed base has no free-joint part.
    """
    lo, hi = spec.joint_limits
    lo = np.where(np.isfinite(lo), lo, -np.pi)
    hi = np.where(np.isfinite(hi), hi, np.pi)
    margin = 0.02 * (hi - lo)
    base: list[np.ndarray] = []
    if spec.floating_base:
        quat = rng.normal(size=4)
        base = [rng.uniform(-1.0, 1.0, size=3), quat / np.linalg.norm(quat)]
    return np.concatenate([*base, rng.uniform(lo + margin, hi - margin)])


def compare_tree(spec: TreeSpec, rng: np.random.Generator, n_states: int) -> dict[str, float]:
    """Largest Pinocchio-MuJoCo disagreement of every tree quantity over ``n_states`` states."""
    if not spec.floating_base:
        raise ConfigError(f"compare_tree expects a floating-base tree; {spec.name!r} is fixed")
    pino = PinocchioModel.from_spec(spec)
    twin = TreeTwin.from_spec(spec)
    perm = joint_permutation(twin.joint_names, pino.joint_names)
    errors = dict.fromkeys(TREE_QUANTITIES, 0.0)
    for _ in range(n_states):
        qpos = random_tree_qpos(spec, rng)
        q = pinocchio_from_mujoco_q(qpos, perm)
        t = velocity_map(qpos, perm)
        pairs = {
            "mass_matrix": (t.T @ pino.mass_matrix(q) @ t, twin.mass_matrix(qpos)),
            "com": (pino.com(q), twin.com(qpos)),
            "com_jacobian": (pino.com_jacobian(q) @ t, twin.com_jacobian(qpos)),
            "frame_pose": (
                np.stack([pino.frame_placement(f, q) for f in spec.frame_names]),
                np.stack([twin.frame_placement(f, qpos) for f in spec.frame_names]),
            ),
        }
        for key, (a, b) in pairs.items():
            errors[key] = max(errors[key], float(np.max(np.abs(a - b))))
    return errors


def run_trial(config: Mapping[str, Any], trial_index: int, seed: int) -> dict[str, Any]:
    """Compare all robots; trial 0 uses the nominal parameters, later trials random ones."""
    rng = make_rng(seed)
    per_robot: dict[str, dict[str, float]] = {}
    for name in robot_names():
        spec = robot_spec(name)
        if trial_index > 0:
            spec = random_parameters(spec, rng)
        per_robot[name] = compare_robot(spec, rng, int(config["states"]))
    metrics = {
        f"{key}_err": max(errs[key] for errs in per_robot.values()) for key in QUANTITIES
    }
    per_tree = {
        name: compare_tree(tree_robot_spec(name), rng, int(config["states"]))
        for name in tree_robot_names()
    }
    for prefix, names in _tree_groups():
        for key in TREE_QUANTITIES:
            metrics[f"{prefix}_{key}_err"] = max(per_tree[n][key] for n in names)
    return {"metrics": metrics, "per_robot": per_robot, "per_tree": per_tree,
            "nominal": trial_index == 0}


def aggregate(records: Sequence[Mapping[str, Any]], config: Mapping[str, Any]) -> dict[str, float]:
    """Largest disagreement over all trials, per quantity, and overall."""
    metrics = {
        f"{key}_err": max(float(r["metrics"][f"{key}_err"]) for r in records) for key in QUANTITIES
    }
    metrics["max_err"] = max(metrics.values())
    metrics["robots"] = float(len(robot_names()))
    groups = _tree_groups()
    for prefix, _ in groups:
        for key in TREE_QUANTITIES:
            name = f"{prefix}_{key}_err"
            metrics[name] = max(float(r["metrics"][name]) for r in records)
    for prefix, _ in groups:
        metrics[f"{prefix}_max_err"] = max(metrics[f"{prefix}_{key}_err"]
                                           for key in TREE_QUANTITIES)
    metrics["trees"] = float(len(groups[0][1]))
    return metrics


def _tree_groups() -> list[tuple[str, tuple[str, ...]]]:
    """Metric prefixes and their trees: ``tree`` (the test trees), then each of HUMANOIDS."""
    tests = tuple(n for n in tree_robot_names() if n not in HUMANOIDS)
    return [("tree", tests), *((name, (name,)) for name in HUMANOIDS)]


def _bars(ax: Axes, records: Sequence[Mapping[str, Any]], group: str,
          names: Sequence[str], quantities: Sequence[str]) -> None:
    """Grouped bars (log scale) of the largest disagreement per robot and quantity."""
    width = 0.8 / len(quantities)
    floor = 1e-17
    for k, key in enumerate(quantities):
        vals = [max(max(float(r[group][n][key]) for r in records), floor) for n in names]
        ax.bar(np.arange(len(names)) + (k - len(quantities) / 2 + 0.5) * width, vals, width,
               label=key)
    ax.axhline(1e-9, color="k", ls="--", lw=1, label="1e-9 tolerance")
    ax.set_yscale("log")
    ax.set_xticks(np.arange(len(names)), names)
    ax.legend(fontsize=7, ncol=4, loc="upper left")


def make_figures(
    records: Sequence[Mapping[str, Any]], metrics: Mapping[str, float], out_dir: Path
) -> list[Path]:
    """Bar charts: largest disagreement per robot and quantity (log scale), with the 1e-9 line.

    Left the planar chains (CasADi, Pinocchio, MuJoCo), right the floating-base trees
    (Pinocchio, MuJoCo).
    """
    fig = new_figure(figsize=(12, 4))
    grid = fig.add_gridspec(1, 2, width_ratios=(3, 1))
    ax = fig.add_subplot(grid[0, 0])
    _bars(ax, records, "per_robot", robot_names(), QUANTITIES)
    ax.set_ylabel("max |difference| (CasADi, Pinocchio, MuJoCo)")
    ax.set_title(f"models-crosscheck over {len(records)} parameter set(s)")
    ax_tree = fig.add_subplot(grid[0, 1])
    _bars(ax_tree, records, "per_tree", tree_robot_names(), TREE_QUANTITIES)
    ax_tree.set_title("floating-base trees (Pinocchio, MuJoCo)")
    return [save_figure(fig, out_dir / "models_crosscheck.png")]


#: ``states`` >= 1: a cross-check that compares nothing must not report agreement.
SCHEMA: Schema = {"states": Count(1, item_bytes=64 * 1024)}

register(
    Experiment(
        name="models-crosscheck",
        description="CasADi, Pinocchio and MuJoCo models of every robot agree (M, b, qdd, c, J_c;"
                    " trees: M, c, J_c, frame poses)",
        budgets={
            "smoke": {"trials": 2, "states": 4},
            "default": {"trials": 6, "states": 40},
            "paper": {"trials": 20, "states": 200},
        },
        run_trial=run_trial,
        aggregate=aggregate,
        make_figures=make_figures,
        schema=SCHEMA,
        thesis_location="DESIGN.md 'One source of truth' (no thesis values)",
    )
)
