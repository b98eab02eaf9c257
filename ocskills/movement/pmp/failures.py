"""The errors of a PMP plan that failed numerically (as opposed to a bug in its inputs).

A policy search over PMP parameters scores a parameter vector whose plan fails as "no
controller" (ch. 8.3); only these errors count as such a failure: AICO's singular or diverging
messages (:class:`~ocskills.core.exceptions.SolverError` and its
:class:`~ocskills.core.exceptions.DivergenceError`, a raw ``numpy.linalg.LinAlgError``), the
non-finite law they leave, which the dynamics rejects
(:class:`~ocskills.core.exceptions.NonFiniteError`), and ``FloatingPointError`` under
``np.errstate(all="raise")``. Configuration, shape and bounds errors are bugs and propagate.
"""

from __future__ import annotations

import numpy as np

from ocskills.core.exceptions import NonFiniteError, SolverError

#: Exception types of a numerically failed plan.
PLAN_FAILURES: tuple[type[Exception], ...] = (
    SolverError, NonFiniteError, np.linalg.LinAlgError, FloatingPointError,
)
