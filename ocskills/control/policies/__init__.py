"""Feedback laws that are neither planners nor tracking controllers: held and scheduled controls."""

from ocskills.control.policies.held import HeldPolicy
from ocskills.control.policies.scheduled_inverse_dynamics import ScheduledInverseDynamics
from ocskills.control.policies.zero import ZeroPolicy

__all__ = ["HeldPolicy", "ScheduledInverseDynamics", "ZeroPolicy"]
