"""Settings of the time-varying LQR (Riccati) solver (:mod:`ocskills.control.lq.planner`)."""

from __future__ import annotations

from dataclasses import dataclass

from numpy.typing import ArrayLike

from ocskills.core.options import check_numbers


@dataclass(frozen=True, eq=False)
class RiccatiOptions:
    """Settings of :func:`~ocskills.control.lq.planner.solve_riccati`.

    The solver linearizes the dynamics and expands the cost once along the initial trajectory
    and solves that LQ problem exactly (eqs. of :mod:`ocskills.control.lq.riccati`); the noise
    only enters the reported expected cost (certainty equivalence).

    Attributes
    ----------
    process_noise : array_like, shape (n_x, n_x) or (T, n_x, n_x), optional
        Covariance ``W_t`` of additive process noise (default none).
    control_noise : array_like, shape (n_u, n_u) or (T, n_u, n_u), optional
        Covariance of additive noise on the applied controls (default none).
    """

    process_noise: ArrayLike | None = None
    control_noise: ArrayLike | None = None

    def __post_init__(self) -> None:
        for name in ("process_noise", "control_noise"):
            if getattr(self, name) is not None:
                check_numbers(self, name, min_ndim=2)
