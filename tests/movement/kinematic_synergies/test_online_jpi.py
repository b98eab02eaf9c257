"""The online JPI balance controller: the same steps as the table, the same PD as the synergies."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import BoundsError, ConfigError
from ocskills.movement.synergies.kinematic import (
    BalanceController,
    Gains,
    JpiTwoStep,
    KinematicSynergies,
    SynergySetup,
)
from ocskills.movement.synergies.kinematic.online_jpi import OnlineJpiController


def test_online_steps_reproduce_the_jpi_table_on_its_path(
    setup: SynergySetup, jpi_synergies: KinematicSynergies,
) -> None:
    # Walking s_x over the grid entries from 0 to +1 with as many step pairs per entry as the
    # table spent, the online controller takes exactly the table's steps: same joint angles
    # (1e-12 rad: the same floating-point operations)
    table = jpi_synergies.x
    ctrl = OnlineJpiController(setup, JpiTwoStep(setup), Gains(50.0, 0.0), 0.008, setup.q_init)
    start = int(np.flatnonzero(table.s == 0.0)[0])
    for k in range(start + 1, table.s.size):
        ctrl.iterations = int(table.iterations[k])
        q = ctrl.targets([table.s[k], 0.0])
        np.testing.assert_allclose(q, setup.q_init + table.offsets[k], atol=1e-12)


def test_online_steps_converge_to_the_pcom_target_off_the_axes(setup: SynergySetup) -> None:
    # At s = (0.4, -0.3), off both axes where no table entry exists, 30 step pairs bring the
    # pCoM (re-evaluated with a fresh Pinocchio model, left sole fixed) to c + h s (1e-9 m), keep
    # the right sole in place (1e-9) and the torso upright (1e-9 rad)
    s = np.array([0.4, -0.3])
    ctrl = OnlineJpiController(setup, JpiTwoStep(setup), Gains(50.0, 0.0), 0.008, setup.q_init,
                               iterations=30)
    q = ctrl.targets(s)
    kin = JpiTwoStep(setup)
    kin.reset(q)
    poses = kin.poses()
    np.testing.assert_allclose(poses.pcom, setup.polygon.center + setup.polygon.half * s,
                               atol=1e-9)
    np.testing.assert_allclose(np.linalg.inv(poses.left) @ poses.right, setup.right_in_left,
                               atol=1e-9)
    np.testing.assert_allclose(poses.upright, setup.upright_rotation, atol=1e-9)


def test_online_pd_is_the_synergies_pd(setup: SynergySetup,
                                       jpi_synergies: KinematicSynergies) -> None:
    # fed the same CoP sequence (seeded), both controllers integrate the same s (exactly):
    # K_P e + K_D de/dt with a backward difference, clipped to [-1, 1]
    rng = np.random.default_rng(5)
    gains = Gains(80.0, 0.1)
    ks = BalanceController(jpi_synergies, gains, 0.008)
    online = OnlineJpiController(setup, JpiTwoStep(setup), gains, 0.008, setup.q_init)
    for cop in rng.normal(0.0, 0.01, (20, 2)):
        ks.update(cop, [0.005, 0.0])
        online.update(cop, [0.005, 0.0])
        np.testing.assert_array_equal(online.s, ks.s)
    assert np.any(ks.s != 0.0)


def test_online_controller_bad_input(setup: SynergySetup) -> None:
    backend = JpiTwoStep(setup)
    with pytest.raises(ConfigError, match="iterations per control step"):
        OnlineJpiController(setup, backend, Gains(50.0, 0.0), 0.008, setup.q_init, iterations=0)
    with pytest.raises(ConfigError, match="gains must be finite and >= 0"):
        OnlineJpiController(setup, backend, Gains(-1.0, 0.0), 0.008, setup.q_init)
    with pytest.raises(BoundsError, match=r"must lie in \[-1, 1\]"):
        OnlineJpiController(setup, backend, Gains(50.0, 0.0), 0.008, setup.q_init,
                            s0=(1.5, 0.0))
