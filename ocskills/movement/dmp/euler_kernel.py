r"""The explicit Euler integration of a DMP's transformation system as a numba kernel.

Per (sub)step of length ``h`` and for every degree of freedom (the hot path of
:func:`~ocskills.movement.dmp.integration.dmp_rollout`),

.. math:: y \leftarrow y + h \dot y, \qquad
          \dot y \leftarrow \dot y + h \big(a_y g - a_y y - a_v \dot y + b_m\big),

with ``a_y = alpha_z beta_z / tau^2``, ``a_v = alpha_z / tau`` and the state-independent input
``b_m`` of :func:`~ocskills.movement.dmp.primitive.drive`. The scalar operations are those of
the numpy update, in its order and without contraction, so the results are the same bit for
bit.
"""

from __future__ import annotations

from ocskills.core.numba_cache import njit
from ocskills.core.types import FloatArray


@njit(cache=True, nogil=True)
def euler_rollout(b: FloatArray, y0: FloatArray, yd0: FloatArray, gy: FloatArray, ay: float,
                  av: float, h: float, substeps: int, y: FloatArray, yd: FloatArray) -> None:
    """Fill ``y[1:]``, ``yd[1:]`` (n_steps + 1, n_dofs) from ``y0``, ``yd0`` (n_dofs,).

    ``b`` (n_steps * substeps, n_dofs) is the input at the start of every sub-step, ``gy``
    (n_dofs,) is ``a_y g``; ``substeps`` sub-steps of ``h`` [s] make one step.
    """
    n_steps = y.shape[0] - 1
    cy = y0.copy()
    cv = yd0.copy()
    for k in range(n_steps):
        for j in range(substeps):
            m = k * substeps + j
            for d in range(cy.shape[0]):
                y_next = cy[d] + h * cv[d]
                cv[d] = cv[d] + h * (gy[d] - ay * cy[d] - av * cv[d] + b[m, d])
                cy[d] = y_next
        y[k + 1] = cy
        yd[k + 1] = cv
