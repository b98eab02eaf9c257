"""Motion templates (ch. 5.2.3, 7.2): parametrized, temporally extended actions and their sets.

This module only re-exports.
"""

from ocskills.movement.templates.balance import BALANCE_BOUNDS, balance_templates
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
    regulator_profile,
)
from ocskills.movement.templates.swingup import (
    BALANCE_AFTER,
    PEAK_ORDER,
    SWINGUP2_BOUNDS,
    SWINGUP_BOUNDS,
    swingup_templates,
)
from ocskills.movement.templates.template import (
    MotionTemplate,
    PDBalancer,
    SetPointRegulator,
    SigmoidTemplate,
    gain_names,
)
from ocskills.movement.templates.template_set import TemplateSet

__all__ = [
    "BALANCE_AFTER",
    "BALANCE_BOUNDS",
    "PEAK_ORDER",
    "START_READINGS",
    "SWINGUP2_BOUNDS",
    "SWINGUP_BOUNDS",
    "Decider",
    "FixedSequence",
    "MotionTemplate",
    "PDBalancer",
    "Segment",
    "SetPointRegulator",
    "SigmoidTemplate",
    "TemplateEpisode",
    "TemplatePolicy",
    "TemplateSet",
    "UniformDecider",
    "ascending_profile",
    "balance_templates",
    "descending_profile",
    "gain_names",
    "height_from_last_torque",
    "pd_profile",
    "regulator_profile",
    "run_episode",
    "run_template",
    "swingup_templates",
]
