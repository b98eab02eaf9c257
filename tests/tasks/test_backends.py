"""Symbolic and MuJoCo backends give the same episode for the same controls and noise seed.

Tolerance: the symbolic model with ``semi_implicit_euler`` (or ``rk4``) and the MuJoCo twin with
``euler`` (or ``rk4``) compute the same discrete map from the same URDF; they differ only by
floating-point round-off in the dynamics (~1e-15 per step), which the unstable balancing and
swing-up dynamics amplify over a few hundred steps to well below 1e-8 relative.
"""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError
from ocskills.tasks import EpisodicTask, make_task, rollout

CASES = [
    ("pendulum-swingup", {"noise_std": 0.5}),
    ("acrobot-swingup", {"noise_std": 0.5, "substeps": 4}),
    ("double-pendulum-swingup", {"noise_std": 0.5}),
    ("balance2-push", {"push": 10.0, "noise_std": 2.0}),
    ("balance4-push", {"push": 5.0}),
]


@pytest.mark.parametrize(("name", "options"), CASES)
@pytest.mark.parametrize("integrator", ["semi_implicit_euler", "rk4"])
def test_same_cost_on_both_backends(name: str, options: dict[str, float],
                                    integrator: str) -> None:
    task = make_task(name, integrator=integrator, **options)
    assert isinstance(task, EpisodicTask)
    rng = np.random.default_rng(11)
    lo, hi = task.control_bounds
    steps = min(task.horizon, 120)
    controls = rng.uniform(0.3 * lo, 0.3 * hi, size=(steps, task.n_u))
    sym = rollout(task, controls, rng=5, backend="symbolic")
    muj = rollout(task, controls, rng=5, backend="mujoco")
    np.testing.assert_array_equal(sym.trajectory.info["noise"], muj.trajectory.info["noise"])
    assert sym.trajectory.n_steps == muj.trajectory.n_steps
    np.testing.assert_allclose(muj.trajectory.states, sym.trajectory.states, rtol=1e-8,
                               atol=1e-9)
    np.testing.assert_allclose(muj.cost, sym.cost, rtol=1e-8)
    assert muj.backend == "mujoco"


def test_explicit_euler_has_no_mujoco_twin() -> None:
    task = make_task("pendulum-swingup", integrator="euler")
    with pytest.raises(ConfigError, match=r"^integrator 'euler' has no MuJoCo counterpart; use "
                                          r"one of semi_implicit_euler, rk4 for "
                                          r"backend='mujoco'$"):
        rollout(task, np.zeros((3, 1)), backend="mujoco")


@pytest.mark.parametrize("name", ["puddle-static", "puddle-dynamic-2d", "viapoint-1d",
                                  "arm3-reach"])
def test_point_mass_tasks_reject_mujoco(name: str) -> None:
    task = make_task(name)
    assert isinstance(task, EpisodicTask)
    with pytest.raises(ConfigError, match="valid backends: symbolic"):
        rollout(task, np.zeros((3, task.n_u)), backend="mujoco")
