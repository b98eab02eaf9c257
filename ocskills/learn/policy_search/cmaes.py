r"""CMA-ES policy search through pycma (thesis ch. 8.2.4 and ch. 9.3.2).

CMA-ES samples ``lambda`` offspring from a Gaussian over the parameters and updates its mean,
step size and full covariance from the best-ranked ones (Hansen and Ostermeier 2001; as a
policy-search method Heidrich-Meisner and Igel 2009):

.. math::

    u_j = m + \sigma y_j, \quad y_j \sim \mathcal N(0, C), \qquad
    m \leftarrow \sum_{j=1}^{\mu} w_j u_{j:\lambda},

with rank-one and rank-mu updates of ``C`` and cumulative step-size adaptation of ``sigma``.
We do not reimplement it: :mod:`cma` (pycma, the reference implementation) does the work.

The search runs in the unit cube of the :class:`BoxSpace` (pycma option ``bounds = [0, 1]``,
its default ``BoundTransform`` maps every offspring into the cube), so the initial step size
``sigma0`` is the thesis' *exploration rate* relative to each parameter's range: 0.05 for the
DMPs of the via-point task (Table 8.3), 0.1 for the PMPs (Tables 8.4, 8.7). pycma draws its
normal samples through our generator (option ``randn``), so a run is reproducible from our seed
and independent of NumPy's global random state.
"""

from __future__ import annotations

import pickle
from collections.abc import Mapping
from typing import Any

import cma
import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ConfigError, SolverError
from ocskills.core.seeding import SeedLike
from ocskills.core.types import FloatArray
from ocskills.learn.policy_search.episode_based import EpisodeBasedSearch
from ocskills.learn.policy_search.search_space import BoxSpace

__all__ = ["CMAES"]

#: pycma options that this wrapper sets itself.
_RESERVED = frozenset({"bounds", "randn", "seed", "verbose", "popsize"})


class _Randn:
    """Picklable ``randn(*shape)`` over a NumPy generator (pycma option ``randn``)."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng

    def __call__(self, *shape: int) -> FloatArray:
        return self.rng.standard_normal(shape)


class CMAES(EpisodeBasedSearch):
    """CMA-ES over a bounded parameter vector, scaled to the unit cube.

    Parameters
    ----------
    space : BoxSpace
        Parameter box (Tables 8.3, 8.4, 8.7).
    mean : array_like, shape (dim,), optional
        Initial mean in parameter units; the box center if omitted.
    exploration_rate : float
        Initial step size ``sigma0`` in unit-cube coordinates (fraction of each range).
    popsize : int, optional
        Offspring per iteration ``lambda``; pycma's default ``4 + floor(3 ln dim)`` if omitted.
    seed : int, Generator, SeedSequence or None
        Source of pycma's normal samples.
    options : mapping, optional
        Further pycma options (e.g. ``{"CMA_diagonal": True}``, ``{"tolx": 1e-12}``); ``bounds``,
        ``randn``, ``seed``, ``verbose`` and ``popsize`` are set by this class.
    """

    def __init__(
        self,
        space: BoxSpace,
        mean: ArrayLike | None = None,
        *,
        exploration_rate: float = 0.1,
        popsize: int | None = None,
        seed: SeedLike = None,
        options: Mapping[str, Any] | None = None,
    ) -> None:
        super().__init__(space, seed=seed)
        if not (np.isfinite(exploration_rate) and exploration_rate > 0):
            raise ConfigError(f"exploration_rate must be > 0, got {exploration_rate!r}")
        if popsize is not None and (int(popsize) != popsize or popsize < 2):
            raise ConfigError(f"popsize must be an integer >= 2, got {popsize!r}")
        extra = dict(options or {})
        clash = sorted(k for k in extra if str(k).lower() in _RESERVED)  # pycma: case-blind
        if clash:
            raise ConfigError(f"pycma options {clash} are set by CMAES; pass them as arguments")
        m0 = space.center if mean is None else space.check(mean, "mean")
        opts: dict[str, Any] = {
            "bounds": [0.0, 1.0],
            "randn": _Randn(self._rng),
            "seed": np.nan,  # no global np.random seeding: all draws come from `randn`
            "verbose": -9,
            **extra,
        }
        if popsize is not None:
            opts["popsize"] = int(popsize)
        self.exploration_rate = float(exploration_rate)
        try:
            self._es = cma.CMAEvolutionStrategy(
                space.to_unit(m0).tolist(), self.exploration_rate, opts
            )
        except (ValueError, TypeError, KeyError) as exc:
            raise ConfigError(f"pycma rejected the CMA-ES configuration: {exc}") from exc

    @property
    def popsize(self) -> int:
        """Offspring per iteration ``lambda``."""
        return int(self._es.popsize)

    @property
    def sigma(self) -> float:
        """Current overall step size in unit-cube coordinates."""
        return float(self._es.sigma)

    @property
    def stop_reason(self) -> str | None:
        """Termination criteria of pycma that are met (e.g. ``"tolfun"``), or ``None``."""
        stop = self._es.stop()
        return ", ".join(f"{k}={v}" for k, v in stop.items()) if stop else None

    def _ask(self) -> FloatArray:
        try:
            u = np.asarray(self._es.ask(), dtype=np.float64)
        except Exception as exc:  # pycma raises plain exceptions on a broken distribution
            raise SolverError(f"pycma ask failed: {exc}") from exc
        return self.space.from_unit(np.clip(u, 0.0, 1.0))

    def _tell(self, params: FloatArray, costs: FloatArray) -> None:
        u = np.clip(self.space.to_unit(params), 0.0, 1.0)
        try:
            self._es.tell(list(u), costs.tolist())
        except Exception as exc:
            raise SolverError(f"pycma tell failed: {exc}") from exc

    def _mean(self) -> FloatArray:
        # the distribution mean mapped into the box (pycma's "favourite" solution)
        return self.space.from_unit(np.clip(self._es.result.xfavorite, 0.0, 1.0))

    def _get_state(self) -> dict[str, Any]:
        # pycma's documented way to checkpoint; the pickle includes our generator (via randn)
        return {"es": pickle.dumps(self._es), "exploration_rate": self.exploration_rate}

    def _set_state(self, state: dict[str, Any]) -> None:
        es = pickle.loads(state["es"])
        self._es = es
        self.exploration_rate = float(state["exploration_rate"])
        randn = es.opts["randn"]
        if isinstance(randn, _Randn):  # share one generator between pycma and this object
            randn.rng.bit_generator.state = self._rng.bit_generator.state
            self._rng = randn.rng
