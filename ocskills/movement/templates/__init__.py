"""Motion templates (ch. 5.2.3, 7.2): parametrized, temporally extended actions and their sets.

This module only re-exports.
"""

from ocskills.movement.templates.execute import (
    Decider,
    FixedSequence,
    Segment,
    TemplateEpisode,
    TemplatePolicy,
    UniformDecider,
    run_episode,
    run_template,
)
from ocskills.movement.templates.profiles import (
    START_READINGS,
    ascending_profile,
    descending_profile,
    height_from_last_torque,
    pd_profile,
)
from ocskills.movement.templates.swingup import (
    BALANCE_AFTER,
    PEAK_ORDER,
    SWINGUP_BOUNDS,
    swingup_templates,
)
from ocskills.movement.templates.template import MotionTemplate, PDBalancer, SigmoidTemplate
from ocskills.movement.templates.template_set import TemplateSet

__all__ = [
    "BALANCE_AFTER",
    "PEAK_ORDER",
    "START_READINGS",
    "SWINGUP_BOUNDS",
    "Decider",
    "FixedSequence",
    "MotionTemplate",
    "PDBalancer",
    "Segment",
    "SigmoidTemplate",
    "TemplateEpisode",
    "TemplatePolicy",
    "TemplateSet",
    "UniformDecider",
    "ascending_profile",
    "descending_profile",
    "height_from_last_torque",
    "pd_profile",
    "run_episode",
    "run_template",
    "swingup_templates",
]
