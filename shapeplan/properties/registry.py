"""The property registry: what a property reads, what it returns, and the order they are decided in.

A property is one function ``Neighbourhood -> PropertyResult``, registered with
:func:`register` under its id with its title and the verdicts it builds on; :data:`REGISTRY`
keeps them in the order they are checked and reported (the properties themselves are in
:mod:`shapeplan.properties.definitions`).

Every property of one check reads one :class:`Neighbourhood`: the system, its scales and a
neighbourhood of the origin sampled with a seeded generator, with the quantities several
properties share computed once. Derivatives of gravity and inertia are analytic: Pinocchio's
gravity derivatives (:meth:`System.gravity_jacobian`), and the inertia's from the Christoffel
symbols that one batched RNEA over a few velocities gives (:meth:`System.mass_derivatives`,
Pinocchio's RNEA derivatives, for charts that bend the coordinates). Each quantity is evaluated
in one batched call at the origin and the samples together.

Each verdict (:class:`PropertyResult`) carries its evidence as JSON-ready numbers (NumPy arrays,
complex numbers and non-finite floats converted).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from ..model.system import System
from ..planners import needed_by

__all__ = ["RELATIVE_TOL", "PropertyResult", "Neighbourhood", "Property", "REGISTRY", "register"]

#: Tolerance of "independent of" / "constant" / "symmetric", relative to the matrix scale.
RELATIVE_TOL = 1e-7


@dataclass(frozen=True)
class PropertyResult:
    """One property's verdict.

    Attributes:
        id: ``"kinetic_symmetry"`` or ``"i"`` … ``"xi"``.
        holds: The verdict.
        evidence: Numbers behind it (JSON-serialisable).
        tolerance: The threshold the deciding number was compared with.
        reason: One sentence in the user's terms when it fails, ``""`` when it holds.
    """

    id: str
    holds: bool
    evidence: dict[str, Any]
    tolerance: float
    reason: str = ""

    @property
    def title(self) -> str:
        return REGISTRY[self.id].title

    def to_dict(self) -> dict[str, Any]:
        return {"id": self.id, "holds": self.holds, "evidence": {**self.evidence, "tolerance": self.tolerance},
                "reason": self.reason, "needed_by": list(needed_by(self.id))}


def _jsonable(a):
    if isinstance(a, (float, np.floating)):
        return float(a) if math.isfinite(a) else str(float(a))
    if a is None or isinstance(a, (str, int)):  # bool is an int
        return a
    if isinstance(a, dict):
        return {k: _jsonable(v) for k, v in a.items()}
    if isinstance(a, (list, tuple)):
        return [_jsonable(x) for x in a]
    if isinstance(a, np.ndarray):
        if not a.ndim:
            return _jsonable(a.item())
        # whole arrays at once when their elements are already JSON numbers (or pairs of them)
        if a.dtype.kind in "biu" or (a.dtype.kind == "f" and np.isfinite(a).all()):
            return a.tolist()
        if a.dtype.kind == "c":
            return np.stack([a.real, a.imag], axis=-1).tolist()
        return [_jsonable(x) for x in a.tolist()]
    if isinstance(a, (np.integer,)):
        return int(a)
    if isinstance(a, complex) or isinstance(a, np.complexfloating):
        return [float(np.real(a)), float(np.imag(a))]
    return a


def _result(pid: str, holds: bool, evidence: dict, tolerance: float, reason: str = "") -> PropertyResult:
    return PropertyResult(pid, bool(holds), _jsonable(evidence), float(tolerance), "" if holds else reason)


class Neighbourhood:
    """What every property function reads: the system, its scales, the sampled neighbourhood.

    Quantities several properties share (inertia over the samples, its derivatives, gravity and
    its Jacobian) are computed once, on first use, each in one batched call of the System at
    the origin and the samples together.
    The verdicts already reached are in ``results`` (properties are evaluated in registry
    order, and a later one may build on an earlier one: (viii) on (vi), (x) and (xi) on (ix)).

    Attributes:
        system: The system checked.
        Q: Neighbourhood samples in the System's coordinates, (samples, n): external
            variables over ±1, shape variables over ±``radius``.
        radius: Half-width of the shape-variable neighbourhood [rad] or [m].
        scale_M: max ``|M|`` (inertia tolerances are relative to it).
        scale_G: ``scale_M`` times the magnitude of gravity (gravity tolerances).
        results: Verdicts so far, by property id.
    """

    def __init__(self, system: System, samples: int, radius: float, seed: int):
        self.system = system
        c = system.coordinates
        self.n, self.m, self.nx, self.ns = system.n, system.m, system.n_x, system.n_s
        self.ext_names, self.shape_names = c.external_names, c.shape_names
        self.g = system.gravity_magnitude
        self.scale_M = max(system.inertia_scale, 1e-12)
        self.scale_G = self.scale_M * max(self.g, 1e-12)
        self.tol_M = RELATIVE_TOL * self.scale_M
        self.tol_G = RELATIVE_TOL * self.scale_G
        rng = np.random.default_rng(seed)
        self.Q = np.zeros((samples, self.n))
        self.Q[:, : self.nx] = rng.uniform(-1.0, 1.0, size=(samples, self.nx))
        self.Q[:, self.nx :] = rng.uniform(-radius, radius, size=(samples, self.ns))
        self.radius = radius
        self.results: dict[str, PropertyResult] = {}
        self._cache: dict[str, Any] = {}

    def _once(self, key, compute):
        if key not in self._cache:
            self._cache[key] = compute()
        return self._cache[key]

    def _at_origin_and(self, samples: int) -> np.ndarray:
        """The origin and the first ``samples`` samples, (1 + samples, n)."""
        return np.vstack([np.zeros(self.n), self.Q[:samples]])

    @property
    def inertia(self) -> np.ndarray:
        """M at the origin and at every sample, (1 + samples, n, n): one batched RNEA without gravity."""
        def compute():
            system = self.system
            return system.mass_matrix(self._at_origin_and(len(self.Q)))
        return self._once("inertia", compute)

    @property
    def gravity_terms(self) -> tuple[np.ndarray, np.ndarray]:
        """G (7, n) and ∂G/∂q (7, n, n) at the origin and the first 6 samples (Pinocchio's gravity derivatives)."""
        def compute():
            return self._bias_terms[0][:7], self.system.gravity_jacobian(self._at_origin_and(6))
        return self._once("G", compute)

    @property
    def all_inertia_derivatives(self) -> np.ndarray:
        """∂M/∂q at the origin and the first 8 samples, (9, n, n, n) indexed [sample, k, i, j]."""
        return self._bias_terms[1]

    @property
    def _bias_terms(self) -> tuple[np.ndarray, np.ndarray]:
        """G (9, n) and ∂M/∂q (9, n, n, n) at the origin and the first 8 samples, from one batched RNEA.

        The velocity terms of the dynamics are the Christoffel symbols of M:
        ``(h(q, v) − G(q))_i = Σ_jk Γ_ijk v_j v_k`` with ``∂M_ij/∂q_k = Γ_ijk + Γ_jik``, so h at
        ``v = 0``, ``e_j`` and ``e_j + e_k`` gives G and the analytic derivatives of M at once.
        """
        def compute():
            system, n = self.system, self.n
            Q = self._at_origin_and(8)
            if system.curved_chart:  # a curved chart: M's derivatives through its Jacobian, sample by sample
                return system.gravity(Q), system.mass_derivatives(Q)
            J, K = np.triu_indices(n)  # velocity e_j + e_k (e_j when j = k), after v = 0
            V = np.zeros((1 + J.size, n))
            V[1 + np.arange(J.size), J] = 1.0
            V[1 + np.arange(J.size), K] = 1.0
            h = system.bias(np.repeat(Q, len(V), axis=0), np.tile(V, (len(Q), 1))).reshape(len(Q), len(V), n)
            G, quadratic = h[:, 0], (h[:, 1:] - h[:, :1]).transpose(0, 2, 1)  # quadratic[s, i, pair]
            diagonal = quadratic[:, :, J == K]  # Γ_ijj, [s, i, j]
            gamma = np.empty((len(Q), n, n, n))  # [s, i, j, k]
            gamma[:, :, J, K] = 0.5 * (quadratic - diagonal[:, :, J] - diagonal[:, :, K])
            gamma[:, :, np.arange(n), np.arange(n)] = diagonal
            gamma[:, :, K, J] = gamma[:, :, J, K]
            return G, (gamma + gamma.transpose(0, 2, 1, 3)).transpose(0, 3, 1, 2)
        return self._once("bias", compute)

    @property
    def inertia_derivatives(self) -> np.ndarray:
        """∂M/∂q at the first 8 samples, (8, n, n, n) indexed [sample, k, i, j]."""
        return self.all_inertia_derivatives[1:]

    @property
    def origin_derivatives(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """At the origin: ``M`` (n, n), ``G`` (n,), ``∂G/∂q`` (n, n) and ``∂M/∂q`` (n, n, n)."""
        G, dG = self.gravity_terms
        return self.inertia[0], G[0], dG[0], self.all_inertia_derivatives[0]


@dataclass(frozen=True)
class Property:
    """One registered property: its id, title and the function that decides it.

    Attributes:
        id: ``"kinetic_symmetry"``, ``"i"`` … ``"xi"`` or ``"hyperbolic"``.
        title: What it says, in one line.
        decide: ``Neighbourhood -> PropertyResult``; its docstring says what is computed.
        needed_by: The planners that rely on it (from :mod:`shapeplan.planners`: each planner
            names the properties it needs).
        uses: The properties whose verdicts it reads (``Neighbourhood.results``), registered before it.
        applies: ``System -> bool``: whether it applies to a robot (None: to every robot); one that
            does not apply is neither decided nor reported for it.
    """

    id: str
    title: str
    decide: Callable[[Neighbourhood], PropertyResult]
    uses: tuple[str, ...] = ()
    applies: Callable[[System], bool] | None = None

    def applies_to(self, system: System) -> bool:
        return self.applies is None or bool(self.applies(system))

    @property
    def needed_by(self) -> tuple[str, ...]:
        return needed_by(self.id)


#: Every property, in the order they are checked and reported.
REGISTRY: dict[str, Property] = {}


def register(pid: str, title: str, uses: tuple[str, ...] = (), applies: Callable[[System], bool] | None = None):
    """Decorator: add a property function to :data:`REGISTRY` under ``pid`` (``uses``, ``applies``: see :class:`Property`)."""

    def add(fun: Callable[[Neighbourhood], PropertyResult]):
        if pid in REGISTRY:
            raise ValueError(f"property '{pid}' registered twice")
        unknown = [u for u in uses if u not in REGISTRY]
        if unknown:
            raise ValueError(f"property '{pid}' uses {', '.join(unknown)}, not registered before it")
        REGISTRY[pid] = Property(pid, title, fun, uses, applies)
        return fun

    return add
