"""Movement representations: DMPs, splines, muscle synergies, planning movement primitives.

DMPs (ch. 5.2.1 and the ch. 8 appendix), cubic splines (ch. 5.2.5), synchronous and time-varying
muscle synergies (ch. 5.1, 5.2.4) and Planning Movement Primitives (ch. 8.2: a via-point intrinsic
cost planned by AICO). This module only re-exports.
"""

from ocskills.movement.dmp.affine_law import dmp_affine_law, pd_affine_law
from ocskills.movement.dmp.imitation import (
    ImitationResult,
    demonstration_derivatives,
    imitate,
    target_forcing,
)
from ocskills.movement.dmp.integration import (
    INTEGRATION_METHODS,
    DmpTrajectory,
    dmp_rollout,
    dmp_step,
)
from ocskills.movement.dmp.parameters import (
    DMP_PARAMETER_BOUNDS,
    DmpParameters,
    dmp_parameter_bounds,
    parameter_size,
)
from ocskills.movement.dmp.policy import (
    AccelerationPD,
    DmpGaussianPolicy,
    DmpPolicy,
    TrackerFactory,
    policy_features,
)
from ocskills.movement.dmp.primitive import (
    BALANCE_DMP_CONFIG,
    DMP_FORMS,
    VIAPOINT_DMP_CONFIG,
    DmpConfig,
    basis_centers,
    basis_functions,
    basis_widths,
    forcing_features,
    forcing_term,
    phase,
)
from ocskills.movement.pmp.evaluation import (
    affine_policy_moments,
    affine_policy_rollout_costs,
    expected_affine_policy_cost,
    simulate_affine_policy,
)
from ocskills.movement.pmp.parameters import (
    BALANCE_PMP_BOUNDS,
    VIAPOINT_PMP_BOUNDS,
    PmpBounds,
    check_pmp_theta,
    from_unit_cube,
    pmp_factors,
    pmp_parameter_bounds,
    pmp_parameter_names,
    pmp_theta,
    pmp_theta_size,
    to_unit_cube,
)
from ocskills.movement.pmp.primitive import (
    PMP_AICO_OPTIONS,
    PlanningMovementPrimitive,
    pmp_aico_options,
    shift_via_points,
)
from ocskills.movement.pmp.viapoint import (
    viapoint_control_cost,
    viapoint_handset_theta,
    viapoint_lqg_cost,
)
from ocskills.movement.splines import SplinePrimitive, evaluate_spline, fit_cubic_spline
from ocskills.movement.synergies.muscle import (
    NMFOptions,
    SynergyFit,
    fit_synergies,
    fit_synergies_nmf,
    fit_synergies_pca,
    match_synergies,
    synchronous_activation,
    synergy_coefficients,
    vaf,
)
from ocskills.movement.synergies.primitive import SynergyPrimitive, shifted_waveforms
from ocskills.movement.synergies.selection import choose_n_synergies, tail_line_mse, vaf_curve
from ocskills.movement.synergies.time_varying import (
    cross_correlation,
    find_onsets,
    fit_coefficients,
    r_squared,
    time_varying_activation,
    update_waveforms,
)
from ocskills.movement.synergies.time_varying_fit import (
    TimeVaryingFit,
    fit_time_varying_synergies,
    polish_onsets,
    shift_synergy,
)

__all__ = [
    "PMP_AICO_OPTIONS",
    "AccelerationPD",
    "BALANCE_DMP_CONFIG",
    "BALANCE_PMP_BOUNDS",
    "DMP_FORMS",
    "DMP_PARAMETER_BOUNDS",
    "DmpConfig",
    "DmpGaussianPolicy",
    "DmpParameters",
    "DmpPolicy",
    "DmpTrajectory",
    "INTEGRATION_METHODS",
    "ImitationResult",
    "PlanningMovementPrimitive",
    "pmp_aico_options",
    "PmpBounds",
    "SplinePrimitive",
    "NMFOptions",
    "SynergyFit",
    "SynergyPrimitive",
    "TimeVaryingFit",
    "TrackerFactory",
    "VIAPOINT_DMP_CONFIG",
    "VIAPOINT_PMP_BOUNDS",
    "affine_policy_moments",
    "affine_policy_rollout_costs",
    "basis_centers",
    "basis_functions",
    "basis_widths",
    "check_pmp_theta",
    "choose_n_synergies",
    "cross_correlation",
    "demonstration_derivatives",
    "dmp_affine_law",
    "dmp_parameter_bounds",
    "dmp_rollout",
    "dmp_step",
    "evaluate_spline",
    "expected_affine_policy_cost",
    "find_onsets",
    "fit_coefficients",
    "fit_cubic_spline",
    "fit_synergies",
    "fit_synergies_nmf",
    "fit_synergies_pca",
    "fit_time_varying_synergies",
    "forcing_features",
    "forcing_term",
    "from_unit_cube",
    "imitate",
    "match_synergies",
    "parameter_size",
    "pd_affine_law",
    "phase",
    "pmp_factors",
    "pmp_parameter_bounds",
    "pmp_parameter_names",
    "pmp_theta",
    "pmp_theta_size",
    "policy_features",
    "polish_onsets",
    "r_squared",
    "shift_synergy",
    "shift_via_points",
    "shifted_waveforms",
    "simulate_affine_policy",
    "synchronous_activation",
    "synergy_coefficients",
    "tail_line_mse",
    "target_forcing",
    "time_varying_activation",
    "to_unit_cube",
    "update_waveforms",
    "vaf",
    "vaf_curve",
    "viapoint_control_cost",
    "viapoint_handset_theta",
    "viapoint_lqg_cost",
]
