"""A law on a coarse planning grid held over the finer control steps of a task."""

from __future__ import annotations

from ocskills.core.exceptions import ConfigError
from ocskills.core.protocols import Policy
from ocskills.core.types import FloatArray


class HeldPolicy:
    """A planner's law at step ``plan_dt`` applied at the finer task step: ``u_t = pi(x, t // r)``.

    Parameters
    ----------
    policy : Policy
        Law on the planning grid (e.g. :class:`~ocskills.control.plan.TimeVaryingLinearPolicy`).
    ratio : int
        ``r = plan_dt / dt`` (>= 1).

    Raises
    ------
    ConfigError
        If ``ratio`` is not a positive integer.
    """

    def __init__(self, policy: Policy, ratio: int) -> None:
        if int(ratio) != ratio or ratio < 1:
            raise ConfigError(f"ratio plan_dt / dt must be a positive integer, got {ratio}")
        self.policy, self.ratio = policy, int(ratio)

    def act(self, x: FloatArray, t: int) -> FloatArray:
        """Control (n_u,) at state ``x`` and task step ``t``."""
        return self.policy.act(x, int(t) // self.ratio)
