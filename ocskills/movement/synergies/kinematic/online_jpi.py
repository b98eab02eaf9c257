r"""The online Jacobian pseudo-inverse balance controller (thesis Sec. 6.4.4, Fig. 6.17).

The baseline the synergies are compared with: the same PD loops on the CoP error (eq. (6.7),
``K_I = 0``) give the parameter rates, integrated and clipped to ``s`` in [-1, 1] as in
:class:`~ocskills.movement.synergies.kinematic.balance.BalanceController`; but instead of a
table look-up, every control step runs ``iterations`` pairs of the two construction steps of
Fig. 6.4 (:class:`~ocskills.movement.synergies.kinematic.two_step.TwoStepIK`, e.g. the plain
pseudo-inverse :class:`~ocskills.movement.synergies.kinematic.jpi_ik.JpiTwoStep`) from the
previous command towards the pCoM target ``c + h s`` (both coordinates at once), and sends the
resulting joint angles to the servos:

.. math:: \Delta q = \bar J^{+} \begin{bmatrix} c + h \odot s - \mathrm{pCoM}(q) \\
          \log(R^* R^T) \end{bmatrix}, \qquad \text{then step 2 (the right foot)}.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ConfigError
from ocskills.core.shapes import FloatArray, check_array
from ocskills.movement.synergies.kinematic.balance import Gains, ParameterLoop
from ocskills.movement.synergies.kinematic.setup import SynergySetup
from ocskills.movement.synergies.kinematic.two_step import TwoStepIK


class OnlineJpiController(ParameterLoop):
    """PD on the CoP, then the JPI steps online (see the module docstring).

    Parameters
    ----------
    setup : SynergySetup
        The robot; its polygon scales ``s`` to the pCoM target.
    backend : TwoStepIK
        The steps (its state is the commanded posture); reset here to ``q0``.
    gains : Gains
        ``K_P`` [1/(m s)], ``K_D`` [1/m], >= 0.
    dt : float
        Control step [s], > 0.
    q0 : array_like, shape (n,)
        Start posture [rad] (e.g. the synergies' ``q(s0)``).
    s0 : array_like, shape (2,)
        Start parameters, in [-1, 1].
    iterations : int
        Step-1/step-2 pairs per control step, >= 1.
    """

    def __init__(self, setup: SynergySetup, backend: TwoStepIK, gains: Gains, dt: float,
                 q0: ArrayLike, s0: ArrayLike = (0.0, 0.0), iterations: int = 1) -> None:
        super().__init__(gains, dt, s0)
        if isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 1:
            raise ConfigError(f"iterations per control step must be an int >= 1, got "
                              f"{iterations!r}")
        self.setup = setup
        self.backend = backend
        self.iterations = iterations
        backend.reset(check_array("q0", q0, (setup.spec.n_joints,)))

    def targets(self, s: ArrayLike) -> FloatArray:
        """Joint angles (n,) [rad] after the JPI steps towards the pCoM of ``s`` (2,)."""
        target = self.setup.polygon.target(s)
        for _ in range(self.iterations):
            self.backend.step_pcom(target)
            if self.setup.double_support:
                self.backend.step_foot()
        return np.asarray(self.backend.poses().q, dtype=float)
