"""Motion templates (ch. 5.2.3, 7.2, ch. 10 appendix): parametrized, temporally extended actions.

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
from ocskills.movement.templates.velocity_profiles import (
    M1Params,
    M2Params,
    ProfileConstants,
    m1_constants,
    m1_desired,
    m2_constants,
    m2_desired,
)
from ocskills.movement.templates.velocity_templates import (
    M1_STARTS,
    M2_STARTS,
    VelocityTemplatePolicy,
    VelocityTemplates,
    velocity_template_box,
)

__all__ = [
    "BALANCE_AFTER",
    "BALANCE_BOUNDS",
    "M1_STARTS",
    "M2_STARTS",
    "M1Params",
    "M2Params",
    "ProfileConstants",
    "VelocityTemplatePolicy",
    "VelocityTemplates",
    "m1_constants",
    "m1_desired",
    "m2_constants",
    "m2_desired",
    "velocity_template_box",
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
