"""``check``: kinetic symmetry and properties (i)–(xi) of METHOD.md §2, each with evidence.

Everything is evaluated in the System's decoupled coordinates, about the upright
equilibrium the loader found (not the zero configuration), on a neighbourhood sampled with
a seeded generator. Derivatives are central differences of Pinocchio quantities with step
``1e-6``; their error (~1e-10 relative) sits far below the tolerances below.

Tolerances (all relative, so that the verdict does not depend on units or robot size):

* "independent of" / "constant" / "symmetric": largest deviation ≤ ``1e-7`` × the matrix
  scale (max ``|M|`` for inertia terms, max ``|M|``·g for gravity terms), per unit of coordinate;
* "rank m" / "invertible": smallest singular value ≥ ``1e-8`` × the largest, and the
  largest not negligible against the same scales;
* "non-zero": norm ≥ ``1e-8`` × scale.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .system import System

__all__ = ["PropertyResult", "PropertyReport", "check", "property_report", "PROPERTY_IDS", "PROPERTY_TITLES"]

PROPERTY_IDS = ("kinetic_symmetry", "i", "ii", "iii", "iv", "v", "vi", "vii", "viii", "ix", "x", "xi")
PROPERTY_TITLES = {
    "kinetic_symmetry": "inertia matrix independent of the external variables",
    "i": "shape variables unactuated, no input coupling (after a change of coordinates)",
    "ii": "as many external as shape variables as inputs (n = 2m)",
    "iii": "gravity independent of the external variables",
    "iv": "M_xx constant",
    "v": "rows of M_xs differentially symmetric",
    "vi": "M_sx full rank near the origin (strong inertial coupling)",
    "vii": "dG_s/dq_s invertible at the origin",
    "viii": "d(M_sx^-1 G_s)/dq_s invertible at the origin",
    "ix": "M_ss full rank near the origin",
    "x": "d(M_ss^-1 G_s)/dq_s invertible at the origin",
    "xi": "M_ss^-1 M_sx non-zero at the origin",
}
#: The properties the planners rely on (METHOD.md §3–§4).
PLANNER_PROPERTIES = ("kinetic_symmetry", "i", "ii", "iii", "iv", "v", "vi", "vii", "viii")

RELATIVE_TOL = 1e-7
RANK_TOL = 1e-8
_STEP = 1e-6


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
        return PROPERTY_TITLES[self.id]

    def to_dict(self) -> dict[str, Any]:
        return {"id": self.id, "holds": self.holds, "evidence": {**self.evidence, "tolerance": self.tolerance},
                "reason": self.reason}


@dataclass(frozen=True)
class PropertyReport:
    """All verdicts for one System.

    Attributes:
        robot: Robot name.
        external, shape: Joint names of the external and shape variables.
        properties: One :class:`PropertyResult` per id of :data:`PROPERTY_IDS`, in that order.
        origin: The upright equilibrium used as origin, by joint name [rad or m].
    """

    robot: str
    external: list[str]
    shape: list[str]
    properties: tuple[PropertyResult, ...]
    origin: dict[str, float] = field(default_factory=dict)

    @property
    def holds(self) -> bool:
        return all(p.holds for p in self.properties)

    def __getitem__(self, property_id: str) -> PropertyResult:
        for p in self.properties:
            if p.id == property_id:
                return p
        raise KeyError(f"no property '{property_id}'; valid: {', '.join(PROPERTY_IDS)}")

    def failing(self) -> list[PropertyResult]:
        return [p for p in self.properties if not p.holds]

    def to_dict(self) -> dict[str, Any]:
        return {"robot": self.robot, "holds": self.holds, "external": self.external, "shape": self.shape,
                "properties": [p.to_dict() for p in self.properties]}

    def table(self) -> str:
        """A readable table for people."""
        lines = [f"robot {self.robot}: external {', '.join(self.external) or '-'}; shape {', '.join(self.shape) or '-'}"]
        if self.origin:
            lines.append("origin (upright equilibrium): " + ", ".join(f"{k} = {v:.6g}" for k, v in self.origin.items()))
        width = max(len(PROPERTY_TITLES[i]) for i in PROPERTY_IDS)
        for p in self.properties:
            mark = "holds" if p.holds else "FAILS"
            lines.append(f"  {p.id:>16}  {mark:5}  {p.title:<{width}}  {_headline(p)}")
            if p.reason:
                lines.append(f"  {'':>16}         -> {p.reason}")
        lines.append("all properties hold" if self.holds else f"{len(self.failing())} propert{'y' if len(self.failing()) == 1 else 'ies'} fail")
        return "\n".join(lines)


def _headline(p: PropertyResult) -> str:
    key = p.evidence.get("headline")
    if key is None:
        return ""
    value = p.evidence.get(key)
    if isinstance(value, float):
        return f"{key} = {value:.3g} (tol {p.tolerance:.1g})"
    if isinstance(value, list) and all(isinstance(v, float) for v in value):
        return f"{key} = [" + ", ".join(f"{v:.4g}" for v in value) + "]"
    return f"{key} = {value}"


def _jsonable(a):
    if isinstance(a, np.ndarray):
        return [_jsonable(x) for x in a.tolist()] if a.ndim else _jsonable(a.item())
    if isinstance(a, (list, tuple)):
        return [_jsonable(x) for x in a]
    if isinstance(a, dict):
        return {k: _jsonable(v) for k, v in a.items()}
    if isinstance(a, (np.floating, float)):
        return float(a) if np.isfinite(a) else str(float(a))
    if isinstance(a, (np.integer,)):
        return int(a)
    if isinstance(a, complex) or isinstance(a, np.complexfloating):
        return [float(np.real(a)), float(np.imag(a))]
    return a


def _result(pid: str, holds: bool, evidence: dict, tolerance: float, reason: str = "") -> PropertyResult:
    return PropertyResult(pid, bool(holds), _jsonable(evidence), float(tolerance), "" if holds else reason)


def _fd(fun, x: np.ndarray) -> np.ndarray:
    """Central differences of ``fun`` (n,) -> array, stacked on a leading axis of size n."""
    out = []
    for k in range(x.size):
        e = np.zeros_like(x)
        e[k] = _STEP
        out.append((fun(x + e) - fun(x - e)) / (2 * _STEP))
    return np.stack(out)


def _names(labels, indices):
    return ", ".join(f"'{labels[i]}'" for i in indices)


def check(system: System, *, samples: int = 24, radius: float = 0.1, seed: int = 0) -> PropertyReport:
    """Check kinetic symmetry and properties (i)–(xi) of METHOD.md §2.

    Args:
        system: The system to check.
        samples: Number of neighbourhood samples.
        radius: Half-width of the neighbourhood of the origin for the shape variables, in
            [rad] or [m]; external variables are sampled over ±1.
        seed: Seed of the neighbourhood samples.
    """
    c = system.coordinates
    n, m, nx, ns = system.n, system.m, system.n_x, system.n_s
    ext_names, shape_names = c.external_names, c.shape_names
    g = system.gravity_magnitude
    scale_M = max(system.inertia_scale, 1e-12)
    scale_G = scale_M * max(g, 1e-12)
    tol_M = RELATIVE_TOL * scale_M
    tol_G = RELATIVE_TOL * scale_G
    rng = np.random.default_rng(seed)
    Q = np.zeros((samples, n))
    Q[:, :nx] = rng.uniform(-1.0, 1.0, size=(samples, nx))
    Q[:, nx:] = rng.uniform(-radius, radius, size=(samples, ns))
    mass = lambda q: system.mass_matrix(q)[0]
    grav = lambda q: system.gravity(q)[0]
    results: list[PropertyResult] = []
    origin = np.zeros(n)

    # kinetic symmetry ------------------------------------------------------------------
    per_coord = {c.independent[k]: float(c.max_dM[k]) for k in range(len(c.independent))}
    results.append(_result(
        "kinetic_symmetry", nx > 0,
        {"headline": "external_count", "external_count": nx, "max_abs_dM_dq": per_coord,
         "relative_to": "max |M| = %.6g" % scale_M},
        RELATIVE_TOL * scale_M,
        "the inertia matrix changes with every joint ("
        + ", ".join(f"{k}: {v:.3g}" for k, v in per_coord.items())
        + "), so no variable is external: nothing can be moved without changing the inertia",
    ))

    # (i) -------------------------------------------------------------------------------
    F = system.F
    target = np.vstack([np.eye(m), np.zeros((n - m, m))]) if n >= m else None
    residual = float(np.abs(F - target).max()) if target is not None and c.decoupled else float("inf")
    if nx != m:
        reason_i = (f"there are {m} inputs ({', '.join(c.actuators)}) but {nx} external variables "
                    f"({', '.join(ext_names) or 'none'}), so no change of coordinates makes the inputs act "
                    "on the external variables alone")
    elif not c.decoupled:
        reason_i = (f"the inputs ({', '.join(c.actuators)}) do not move the external variables "
                    f"({', '.join(ext_names)}) independently (F_x is singular), so the input coupling cannot be removed")
    else:
        reason_i = "after the change of coordinates the input matrix is not [I; 0]"
    results.append(_result(
        "i", c.decoupled and residual <= 1e-9,
        {"headline": "residual", "residual": residual, "decoupled": c.decoupled, "inputs": list(c.actuators),
         "F": F, "change_of_coordinates": c.describe()},
        1e-9, reason_i,
    ))

    # (ii) ------------------------------------------------------------------------------
    results.append(_result(
        "ii", nx == ns == m,
        {"headline": "counts", "counts": f"n={n}, m={m}, external={nx}, shape={ns}", "n": n, "m": m,
         "external": nx, "shape": ns},
        0.0,
        f"{n} coordinates with {m} inputs: the class needs n = 2m, as many shape variables "
        f"({ns}: {', '.join(shape_names) or 'none'}) and external variables ({nx}: {', '.join(ext_names) or 'none'}) "
        f"as inputs ({m})" + _lock_hint(shape_names, ns - nx),
    ))

    # (iii): V independent of q_x  <=>  G_x = ∂V/∂q_x vanishes everywhere (then G is too) ----
    dG, Gx, worst = 0.0, 0.0, None
    if nx:
        for q in Q[:6]:
            gx = np.abs(grav(q)[:nx])
            d = np.abs(_fd(grav, q)[:nx]).max(axis=1)
            if max(gx.max(), d.max()) > max(Gx, dG):
                worst = int(np.argmax(np.maximum(gx, d)))
            Gx, dG = max(Gx, float(gx.max())), max(dG, float(d.max()))
    results.append(_result(
        "iii", nx > 0 and Gx <= tol_G and dG <= tol_G,
        {"headline": "max_abs_Gx", "max_abs_Gx": Gx, "max_abs_dG_dqx": dG},
        tol_G,
        "no external variables" if nx == 0 else
        f"gravity acts on the external variable '{ext_names[worst] if worst is not None else '?'}' "
        f"(|G_x| up to {Gx:.3g}, |dG/dq_x| up to {dG:.3g}): the potential energy changes when the robot moves "
        "(a slope, or an external joint whose axis is tilted against gravity)",
    ))

    # (iv), (v): derivatives of M over the neighbourhood ---------------------------------
    dMxx, asym = 0.0, 0.0
    if nx and ns:
        for q in Q[:8]:
            dM = _fd(mass, q)[nx:]  # (ns, n, n): ∂M/∂q_s[k]
            dMxx = max(dMxx, float(np.abs(dM[:, :nx, :nx]).max()))
            # row i of M_xs: J_i[a, k] = ∂M_xs[i, a]/∂q_s[k]
            J = dM[:, :nx, nx:].transpose(1, 2, 0)
            asym = max(asym, float(np.abs(J - J.transpose(0, 2, 1)).max()))
    results.append(_result(
        "iv", nx > 0 and ns > 0 and dMxx <= tol_M,
        {"headline": "max_abs_dMxx_dqs", "max_abs_dMxx_dqs": dMxx},
        tol_M,
        "no external or no shape variables" if not (nx and ns) else
        f"M_xx, the inertia the inputs see, changes with the shape variables ({', '.join(shape_names)}) by up to {dMxx:.3g} per unit",
    ))
    results.append(_result(
        "v", nx > 0 and ns > 0 and asym <= tol_M,
        {"headline": "max_asymmetry", "max_asymmetry": asym},
        tol_M,
        "no external or no shape variables" if not (nx and ns) else
        f"a row of M_xs is not a gradient field: its Jacobian in ({', '.join(shape_names)}) is asymmetric by {asym:.3g}, "
        "so the Coriolis terms depend on the external velocities",
    ))

    # (vi), (ix): ranks over the neighbourhood ---------------------------------------------
    Ms = system.mass_matrix(np.vstack([origin, Q]))
    Msx = Ms[:, nx:, :nx]
    Mss = Ms[:, nx:, nx:]

    def rank_property(pid, block, label, square_needed):
        if block.shape[1] == 0 or block.shape[2] == 0:
            return _result(pid, False, {"headline": "shape", "shape": list(block.shape[1:])}, RANK_TOL,
                           f"{label} is empty: there are no {'shape' if block.shape[1] == 0 else 'external'} variables")
        sv = np.linalg.svd(block, compute_uv=False)
        ratio = float((sv[:, -1] / np.maximum(sv[:, 0], 1e-300)).min())
        square = block.shape[1] == block.shape[2]
        ok = ratio >= RANK_TOL and sv[:, 0].max() >= RANK_TOL * scale_M and (square or not square_needed)
        ev = {"headline": "min_sv_ratio", "min_sv_ratio": ratio, "smallest_singular_value": float(sv[:, -1].min()),
              "largest_singular_value": float(sv[:, 0].max()), "singular_values_at_origin": sv[0],
              "samples": int(block.shape[0]), "radius": radius}
        if not square and square_needed:
            why = f"{label} is {block.shape[1]}x{block.shape[2]}, not square, because (ii) fails"
        else:
            why = (f"{label} loses rank near the origin (smallest/largest singular value {ratio:.3g}): "
                   "the shape variables do not couple inertially to the external ones")
        return _result(pid, ok, ev, RANK_TOL, why)

    vi = rank_property("vi", Msx, "M_sx", True)

    # Jacobians at the origin ------------------------------------------------------------
    def jac_property(pid, fun, label, ref, reason_extra=""):
        if ns == 0:
            return _result(pid, False, {"headline": "shape", "shape": 0}, RANK_TOL, "there are no shape variables")
        try:
            J = _fd(fun, np.zeros(ns)).T  # (rows, ns): J[i, k] = ∂f_i/∂q_s[k]
        except np.linalg.LinAlgError:
            return _result(pid, False, {"headline": "singular", "singular": True}, RANK_TOL,
                           f"{label} cannot be formed: the matrix to invert is singular at the origin")
        sv = np.linalg.svd(J, compute_uv=False)
        square = J.shape[0] == J.shape[1]
        ok = square and sv.size and sv[-1] >= RANK_TOL * max(sv[0], 0) and sv[0] >= RANK_TOL * ref
        ev = {"headline": "singular_values", "singular_values": sv, "jacobian": J}
        if square:
            ev["eigenvalues"] = np.linalg.eigvals(J)
        if not square:
            why = f"{label} is {J.shape[0]}x{J.shape[1]}, not square, because (ii) fails"
        elif sv.size == 0 or sv[0] < RANK_TOL * ref:
            why = f"{label} is zero at the origin: gravity does not act on the shape variables ({', '.join(shape_names)}){reason_extra}"
        else:
            why = f"{label} is singular at the origin (singular values {', '.join(f'{s:.3g}' for s in sv)}){reason_extra}"
        return _result(pid, bool(ok), ev, RANK_TOL, why)

    def full(qs):
        q = np.zeros(n)
        q[nx:] = qs
        return q

    def Gs(qs):
        return system.gravity(full(qs))[0, nx:]

    def Msx_inv_Gs(qs):
        M = system.mass_matrix(full(qs))[0]
        return np.linalg.solve(M[nx:, :nx], Gs(qs))

    def Mss_inv_Gs(qs):
        M = system.mass_matrix(full(qs))[0]
        return np.linalg.solve(M[nx:, nx:], Gs(qs))

    vii = jac_property("vii", Gs, "dG_s/dq_s", scale_G)
    if nx == ns and nx > 0 and vi.holds:
        viii = jac_property("viii", Msx_inv_Gs, "d(M_sx^-1 G_s)/dq_s", g)
        if viii.holds:
            K = -np.array(viii.evidence["jacobian"])
            viii = PropertyResult("viii", True, {**viii.evidence, "K_qs_to_qddx": _jsonable(K),
                                                 "K0": _jsonable(np.linalg.inv(K))}, viii.tolerance)
    else:
        viii = _result("viii", False, {"headline": "formed", "formed": False}, RANK_TOL,
                       "M_sx^-1 G_s cannot be formed because M_sx is not invertible (see (vi))")
    ix = rank_property("ix", Mss, "M_ss", True)
    if ix.holds:
        x = jac_property("x", Mss_inv_Gs, "d(M_ss^-1 G_s)/dq_s", g)
        if x.holds:
            lam = np.linalg.eigvals(-np.array(x.evidence["jacobian"]))
            x = PropertyResult("x", True, {**x.evidence, "zero_dynamics_eigenvalues":
                                           _jsonable(np.concatenate([np.sqrt(lam + 0j), -np.sqrt(lam + 0j)]))},
                               x.tolerance)
    else:
        x = _result("x", False, {"headline": "formed", "formed": False}, RANK_TOL,
                    "M_ss^-1 G_s cannot be formed because M_ss is not invertible (see (ix))")
    if ix.holds and nx and ns:
        coupling = np.linalg.solve(Mss[0], Msx[0])
        norm = float(np.abs(coupling).max())
        xi = _result("xi", norm >= RANK_TOL, {"headline": "max_abs", "max_abs": norm, "M_ss_inv_M_sx": coupling},
                     RANK_TOL, "M_ss^-1 M_sx is zero at the origin: moving the external variables does not move the shape variables")
    else:
        xi = _result("xi", False, {"headline": "formed", "formed": False}, RANK_TOL,
                     "M_ss^-1 M_sx cannot be formed (see (ix))" if not ix.holds else "no external or no shape variables")
    results.extend([vi, vii, viii, ix, x, xi])
    order = {pid: k for k, pid in enumerate(PROPERTY_IDS)}
    results.sort(key=lambda p: order[p.id])
    eq = system.equilibrium
    origin_names = {c.independent[k]: float(eq.r[k]) for k in c.shape} if eq is not None else {}
    return PropertyReport(system.name, ext_names, shape_names, tuple(results), origin_names)


#: Reports already computed with the default arguments, per System.
_REPORTS: "weakref.WeakKeyDictionary[System, PropertyReport]" = weakref.WeakKeyDictionary()


def property_report(system: System) -> PropertyReport:
    """:func:`check` with its default arguments, computed once per System and then cached."""
    report = _REPORTS.get(system)
    if report is None:
        report = _REPORTS[system] = check(system)
    return report


def _lock_hint(shape_names, extra: int) -> str:
    """For (ii): with more shape than external variables, the joints that could be locked."""
    if extra <= 0:
        return ""
    joints = list(dict.fromkeys(name.split("[")[0] for name in shape_names))
    return (f"; {extra} shape variable(s) too many: lock the joints that are not part of the balancing "
            f"problem (--lock PATTERN[=VALUE] or the sidecar's [lock]); joints that could be locked: "
            f"{', '.join(joints)}")
