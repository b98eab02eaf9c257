"""Feedback laws ``act(x, t) -> u`` (:class:`~ocskills.core.protocols.Policy`) for any task.

The planners' time-varying law is :class:`~ocskills.control.plan.TimeVaryingLinearPolicy`; this
package holds the other laws that are not tied to one experiment: held and zero controls,
scheduled inverse dynamics and linear state feedback.
"""

from ocskills.control.policies.held import HeldPolicy
from ocskills.control.policies.linear_feedback import LinearFeedback
from ocskills.control.policies.scheduled_inverse_dynamics import ScheduledInverseDynamics
from ocskills.control.policies.zero import ZeroPolicy

__all__ = ["HeldPolicy", "LinearFeedback", "ScheduledInverseDynamics", "ZeroPolicy"]
