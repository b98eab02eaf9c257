"""Feedback laws ``act(x, t) -> u`` (:class:`~ocskills.core.protocols.Policy`) for any task.

The planners' time-varying law is :class:`~ocskills.control.plan.TimeVaryingLinearPolicy`; this
package holds the other laws that are not tied to one experiment.
"""

from ocskills.control.policies.linear_feedback import LinearFeedback

__all__ = ["LinearFeedback"]
