"""Local controllers of adaptive state graphs (thesis ch. 3): plans between nearby states."""

from ocskills.control.local.bang_bang import (
    AxisProfile,
    BangBangController,
    axis_min_time,
    axis_profile,
    profile_state,
)
from ocskills.control.local.local_plan import LocalController, LocalPlan
from ocskills.control.local.straight_line import StraightLineController

__all__ = [
    "AxisProfile",
    "BangBangController",
    "LocalController",
    "LocalPlan",
    "StraightLineController",
    "axis_min_time",
    "axis_profile",
    "profile_state",
]
