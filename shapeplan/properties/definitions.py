"""The properties: kinetic symmetry, (i)–(xi) of METHOD.md §2 and what the exact planner needs.

One function per property, registered with :func:`~shapeplan.properties.registry.register`
under its id, in the order they are checked and reported (:data:`PROPERTY_IDS`). Besides
(i)–(xi), ``hyperbolic`` checks what the exact planner (stable inversion) needs: zero dynamics
about the upright with unstable rates λ > 0.

Everything is evaluated in the System's decoupled coordinates, about the upright
equilibrium the loader found (not the zero configuration), on the sampled
:class:`~shapeplan.properties.registry.Neighbourhood`.

Tolerances (all relative, so that the verdict does not depend on units or robot size):

* "independent of" / "constant" / "symmetric": largest deviation ≤ ``1e-7`` × the matrix
  scale (max ``|M|`` for inertia terms, max ``|M|``·g for gravity terms), per unit of coordinate;
* "rank m" / "invertible": smallest singular value ≥ ``1e-8`` × the largest, and the
  largest not negligible against the same scales;
* "non-zero": norm ≥ ``1e-8`` × scale.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
import pinocchio as pin

from ..formatting import plural
from ..model.output_form import output_linearization
from ..model.system import System
from ..planners import BASE_PROPERTIES
from .registry import REGISTRY, RELATIVE_TOL, Neighbourhood, PropertyResult, _jsonable, _result, register

__all__ = ["RANK_TOL", "PROPERTY_IDS", "PROPERTY_TITLES", "PLANNER_PROPERTIES"]

#: Tolerance of "rank m" / "invertible" (smallest singular value against the largest) and "non-zero".
RANK_TOL = 1e-8


@register("kinetic_symmetry", "inertia matrix independent of the external variables")
def _kinetic_symmetry(nb: Neighbourhood) -> PropertyResult:
    """At least one coordinate leaves M unchanged (the loader's split, with its max |∂M/∂r_k|)."""
    c = nb.system.coordinates
    per_coord = {c.independent[k]: float(c.max_dM[k]) for k in range(len(c.independent))}
    return _result(
        "kinetic_symmetry", nb.nx > 0,
        {"headline": "external_count", "external_count": nb.nx, "max_abs_dM_dq": per_coord,
         "relative_to": "max |M| = %.6g" % nb.scale_M},
        RELATIVE_TOL * nb.scale_M,
        "the inertia matrix changes with every joint ("
        + ", ".join(f"{k}: {v:.3g}" for k, v in per_coord.items())
        + "), so no variable is external: nothing can be moved without changing the inertia",
    )


@register("i", "shape variables unactuated, no input coupling (after a change of coordinates)")
def _no_input_coupling(nb: Neighbourhood) -> PropertyResult:
    """The actuation in the decoupled coordinates is ``[I; 0]`` (residual of F against it)."""
    c, n, m, nx = nb.system.coordinates, nb.n, nb.m, nb.nx
    F = nb.system.F
    target = np.vstack([np.eye(m), np.zeros((n - m, m))]) if n >= m else None
    residual = float(np.abs(F - target).max()) if target is not None and c.decoupled else float("inf")
    if nx != m:
        reason = (f"there are {plural(m, 'input')} ({', '.join(c.actuators)}) but {plural(nx, 'external variable')} "
                  f"({', '.join(nb.ext_names) or 'none'}), so no change of coordinates makes the inputs act "
                  "on the external variables alone")
    elif not c.decoupled:
        reason = (f"the inputs ({', '.join(c.actuators)}) do not move the external variables "
                  f"({', '.join(nb.ext_names)}) independently (F_x is singular), so the input coupling cannot be removed")
    else:
        reason = "after the change of coordinates the input matrix is not [I; 0]"
    return _result(
        "i", c.decoupled and residual <= 1e-9,
        {"headline": "residual", "residual": residual, "decoupled": c.decoupled, "inputs": list(c.actuators),
         "F": F, "change_of_coordinates": c.describe()},
        1e-9, reason,
    )


@register("ii", "as many external as shape variables as inputs (n = 2m)")
def _counts(nb: Neighbourhood) -> PropertyResult:
    """Counts of coordinates, inputs, external and shape variables."""
    n, m, nx, ns = nb.n, nb.m, nb.nx, nb.ns
    return _result(
        "ii", nx == ns == m,
        {"headline": "counts", "counts": f"n={n}, m={m}, external={nx}, shape={ns}", "n": n, "m": m,
         "external": nx, "shape": ns},
        0.0,
        f"{plural(n, 'coordinate')} with {plural(m, 'input')}: the class needs n = 2m, as many shape variables "
        f"({ns}: {', '.join(nb.shape_names) or 'none'}) and external variables ({nx}: {', '.join(nb.ext_names) or 'none'}) "
        f"as inputs ({m})" + _lock_hint(nb.shape_names, ns - nx, nb.system.model_info.ground_joints)
        + _surplus_external_hint(nb) + _actuated_hint(nb),
    )


def _actuated_hint(nb: Neighbourhood) -> str:
    """For (ii): with more inputs than external variables, where each input came from and which to name."""
    c, info = nb.system.coordinates, nb.system.model_info
    if nb.m <= nb.nx or not c.actuators or nb.ns > nb.nx:  # surplus shape joints: locking them drops their motors
        return ""
    sources = info.input_sources if len(info.input_sources) == len(c.actuators) else ("",) * len(c.actuators)
    said = ", ".join(f"'{name}' ({source})" if source else f"'{name}'" for name, source in zip(c.actuators, sources))
    shape_joints = {n.split("[")[0] for n in nb.shape_names}
    keep = [name for name in c.actuators if not set(name.split("+")) & shape_joints]
    suggest = f": --actuated {','.join(j for name in keep for j in name.split('+'))}" if 0 < len(keep) <= nb.nx else ""
    return (f"; {plural(nb.m - nb.nx, 'input')} too many: the inputs are {said}; a balancing robot's shape "
            "joints are passive, so if the file declares a motor the robot does not have (a dummy transmission, "
            f"an effort on a passive joint), name the real motors{suggest}")


def _surplus_external_hint(nb: Neighbourhood) -> str:
    """For (ii): with more external than shape variables, the file's joints among the external ones.

    Such a joint (a camera's pan, a caster's swivel) moves mass without changing the robot's inertia,
    so the split reads it as external, but nothing balances on it: the class holds once it is locked.
    Joints no input drives are named first; driven ones only when those are too few, and then as
    candidates (a world-rooted robot's own ground joint is among them).
    """
    surplus = nb.nx - nb.ns
    if surplus <= 0:
        return ""
    generated = set(nb.system.model_info.ground_joints)
    driven = {j for name in nb.system.coordinates.actuators for j in name.split("+")}
    joints = [j for j in dict.fromkeys(name.split("[")[0] for name in nb.ext_names) if j not in generated]
    idle = [j for j in joints if j not in driven]
    lock = "lock the joints that are not part of the balancing problem"
    options = "holds them at 0, --lock JOINT=VALUE at a pose, or the sidecar's [lock])"
    if len(idle) >= surplus:
        return (f"; {plural(surplus, 'external variable')} too many: no input drives "
                f"{', '.join(repr(j) for j in idle)}; {lock} (--lock {','.join(idle)} {options}")
    if not joints:
        return ""
    said = ", ".join(f"'{j}'" + ("" if j in driven else " (no input drives it)") for j in joints)
    if generated:  # the ground is the model's own: every external joint of the file is beside the balancing
        return (f"; {plural(surplus, 'external variable')} too many: {said} "
                f"{'is a joint' if len(joints) == 1 else 'are joints'} of the file that the balancing does not use; "
                f"{lock} (--lock {','.join(joints)} {options}")
    return (f"; {plural(surplus, 'external variable')} too many among the file's joints {said}; {lock} "
            f"(--lock JOINT {options}")


def _lock_hint(shape_names, extra: int, generated: tuple[str, ...] = ()) -> str:
    """For (ii): with more shape than external variables, the file's joints that could be locked.

    When every surplus shape variable is one the ground model made (a ground coordinate the
    inertia depends on), locking cannot help: say what does.
    """
    if extra <= 0:
        return ""
    joints = [j for j in dict.fromkeys(name.split("[")[0] for name in shape_names) if j not in generated]
    ground = [j for j in dict.fromkeys(name.split("[")[0] for name in shape_names)
              if j in generated and j.startswith("ground_")]
    if not joints and ground:
        return (f"; the inertia depends on the ground model's own coordinate(s) {', '.join(ground)}, which no lock "
                "changes: the contact body's mass is not symmetric about its axle or centre (see the warnings "
                "for what was read from the file)")
    return (f"; {plural(extra, 'shape variable')} too many: lock the joints that are not part of the balancing "
            f"problem (--lock PATTERN[=VALUE] or the sidecar's [lock]); joints that could be locked: "
            f"{', '.join(joints)}")


@register("iii", "gravity independent of the external variables")
def _gravity_symmetry(nb: Neighbourhood) -> PropertyResult:
    """``G_x`` and ``∂G/∂q_x`` (Pinocchio's gravity derivatives) vanish at 6 samples: V is independent of q_x."""
    nx = nb.nx
    dG, Gx, worst = 0.0, 0.0, None
    if nx:
        G, J = (a[1:] for a in nb.gravity_terms)  # at the 6 samples; J[s, i, k] = ∂G_i/∂q_k
        gx = np.abs(G[:, :nx])
        d = np.abs(J[:, :, :nx]).max(axis=1)  # |∂G/∂q_x[k]| over all rows, per sample
        per_coordinate = np.maximum(gx, d)
        Gx, dG = float(gx.max()), float(d.max())
        top = int(np.argmax(per_coordinate.max(axis=1)))  # the sample where gravity acts most
        if per_coordinate[top].max() > 0.0:
            worst = int(np.argmax(per_coordinate[top]))
    return _result(
        "iii", nx > 0 and Gx <= nb.tol_G and dG <= nb.tol_G,
        {"headline": "max_abs_Gx", "max_abs_Gx": Gx, "max_abs_dG_dqx": dG},
        nb.tol_G,
        "no external variables" if nx == 0 else
        f"gravity acts on the external variable '{nb.ext_names[worst] if worst is not None else '?'}' "
        f"(|G_x| up to {Gx:.3g}, |dG/dq_x| up to {dG:.3g}): the potential energy changes when the robot moves "
        "(a slope, or an external joint whose axis is tilted against gravity)",
    )


@register("iv", "M_xx constant")
def _mxx_constant(nb: Neighbourhood) -> PropertyResult:
    """``∂M_xx/∂q_s`` (analytic: ``Neighbourhood.inertia_derivatives``) vanishes at 8 samples."""
    nx, ns = nb.nx, nb.ns
    dMxx = float(np.abs(nb.inertia_derivatives[:, nx:, :nx, :nx]).max()) if nx and ns else 0.0
    return _result(
        "iv", nx > 0 and ns > 0 and dMxx <= nb.tol_M,
        {"headline": "max_abs_dMxx_dqs", "max_abs_dMxx_dqs": dMxx},
        nb.tol_M,
        "no external or no shape variables" if not (nx and ns) else
        f"M_xx, the inertia the inputs see, changes with the shape variables ({', '.join(nb.shape_names)}) by up to {dMxx:.3g} per unit",
    )


@register("v", "rows of M_xs differentially symmetric")
def _mxs_symmetric(nb: Neighbourhood) -> PropertyResult:
    """Each row i of M_xs has a symmetric Jacobian ``∂M_xs[i, a]/∂q_s[k]`` at 8 samples."""
    nx, ns = nb.nx, nb.ns
    asym = 0.0
    if nx and ns:
        dM = nb.inertia_derivatives[:, nx:]  # (8, ns, n, n): ∂M/∂q_s[k]
        J = dM[:, :, :nx, nx:].transpose(0, 2, 3, 1)  # [s, i, a, k]
        asym = float(np.abs(J - J.transpose(0, 1, 3, 2)).max())
    return _result(
        "v", nx > 0 and ns > 0 and asym <= nb.tol_M,
        {"headline": "max_asymmetry", "max_asymmetry": asym},
        nb.tol_M,
        "no external or no shape variables" if not (nx and ns) else
        f"a row of M_xs is not a gradient field: its Jacobian in ({', '.join(nb.shape_names)}) is asymmetric by {asym:.3g}, "
        "so the Coriolis terms depend on the external velocities",
    )


def _rank_property(nb: Neighbourhood, pid: str, block: np.ndarray, label: str) -> PropertyResult:
    if block.shape[1] == 0 or block.shape[2] == 0:
        return _result(pid, False, {"headline": "shape", "shape": list(block.shape[1:])}, RANK_TOL,
                       f"{label} is empty: there are no {'shape' if block.shape[1] == 0 else 'external'} variables")
    sv = np.linalg.svd(block, compute_uv=False)
    ratio = float((sv[:, -1] / np.maximum(sv[:, 0], 1e-300)).min())
    square = block.shape[1] == block.shape[2]
    ok = ratio >= RANK_TOL and sv[:, 0].max() >= RANK_TOL * nb.scale_M and square
    ev = {"headline": "min_sv_ratio", "min_sv_ratio": ratio, "smallest_singular_value": float(sv[:, -1].min()),
          "largest_singular_value": float(sv[:, 0].max()), "singular_values_at_origin": sv[0],
          "samples": int(block.shape[0]), "radius": nb.radius}
    if not square:
        why = f"{label} is {block.shape[1]}x{block.shape[2]}, not square, because (ii) fails"
    else:
        why = (f"{label} loses rank near the origin (smallest/largest singular value {ratio:.3g}): "
               "the shape variables do not couple inertially to the external ones")
    return _result(pid, ok, ev, RANK_TOL, why)


def _jacobian_property(nb: Neighbourhood, pid: str, jacobian: Callable[[], np.ndarray], label: str,
                       ref: float) -> PropertyResult:
    """A Jacobian at the origin that must be square and invertible; ``jacobian()`` builds it."""
    if nb.ns == 0:
        return _result(pid, False, {"headline": "shape", "shape": 0}, RANK_TOL, "there are no shape variables")
    try:
        J = jacobian()  # (rows, ns): J[i, k] = ∂f_i/∂q_s[k]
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
        why = f"{label} is zero at the origin: gravity does not act on the shape variables ({', '.join(nb.shape_names)})"
    else:
        why = f"{label} is singular at the origin (singular values {', '.join(f'{s:.3g}' for s in sv)})"
    return _result(pid, bool(ok), ev, RANK_TOL, why)


def _inverse_times_gravity_jacobian(nb: Neighbourhood, rows: slice) -> np.ndarray:
    """``∂(M_sr⁻¹ G_s)/∂q_s`` at the origin for the block ``M_sr = M[s, rows]`` (analytic).

    ``∂(M⁻¹G)/∂q_k = M⁻¹ (∂G/∂q_k − ∂M/∂q_k M⁻¹ G)``, with Pinocchio's derivatives of G and M.
    """
    nx = nb.nx
    M, G, dG, dM = nb.origin_derivatives
    block = M[nx:, rows]
    y = np.linalg.solve(block, G[nx:])
    # column k: ∂G_s/∂q_s[k] − ∂M_sr/∂q_s[k] y, all solved at once
    rhs = dG[nx:, nx:] - np.einsum("kij,j->ik", dM[nx:, nx:, rows], y)
    return np.linalg.solve(block, rhs)


@register("vi", "M_sx full rank near the origin (strong inertial coupling)")
def _msx_rank(nb: Neighbourhood) -> PropertyResult:
    """Singular values of M_sx at the origin and at every sample."""
    return _rank_property(nb, "vi", nb.inertia[:, nb.nx :, : nb.nx], "M_sx")


@register("vii", "dG_s/dq_s invertible at the origin")
def _gravity_stiffness(nb: Neighbourhood) -> PropertyResult:
    """``∂G_s/∂q_s`` at the origin (Pinocchio's gravity derivatives): square and invertible."""
    nx = nb.nx
    return _jacobian_property(nb, "vii", lambda: nb.origin_derivatives[2][nx:, nx:], "dG_s/dq_s", nb.scale_G)


@register("viii", "d(M_sx^-1 G_s)/dq_s invertible at the origin", uses=("vi",))
def _static_gain(nb: Neighbourhood) -> PropertyResult:
    """``∂(M_sx⁻¹ G_s)/∂q_s`` at the origin; its negative is K (shape to external acceleration), K⁰ = K⁻¹."""
    nx, ns = nb.nx, nb.ns
    if not (nx == ns and nx > 0 and nb.results["vi"].holds):
        return _result("viii", False, {"headline": "formed", "formed": False}, RANK_TOL,
                       "M_sx^-1 G_s cannot be formed because M_sx is not invertible (see (vi))")
    viii = _jacobian_property(nb, "viii", lambda: _inverse_times_gravity_jacobian(nb, slice(0, nx)),
                              "d(M_sx^-1 G_s)/dq_s", nb.g)
    if viii.holds:
        K = -np.array(viii.evidence["jacobian"])
        viii = PropertyResult("viii", True, {**viii.evidence, "K_qs_to_qddx": _jsonable(K),
                                             "K0": _jsonable(np.linalg.inv(K)), "K0_units": _gain_units(nb)},
                              viii.tolerance)
    return viii


@register("ix", "M_ss full rank near the origin")
def _mss_rank(nb: Neighbourhood) -> PropertyResult:
    """Singular values of M_ss at the origin and at every sample."""
    return _rank_property(nb, "ix", nb.inertia[:, nb.nx :, nb.nx :], "M_ss")


@register("x", "d(M_ss^-1 G_s)/dq_s invertible at the origin", uses=("ix",))
def _zero_dynamics_stiffness(nb: Neighbourhood) -> PropertyResult:
    """``∂(M_ss⁻¹ G_s)/∂q_s`` at the origin, with the zero-dynamics eigenvalues ±sqrt(eig(−J))."""
    if not nb.results["ix"].holds:
        return _result("x", False, {"headline": "formed", "formed": False}, RANK_TOL,
                       "M_ss^-1 G_s cannot be formed because M_ss is not invertible (see (ix))")
    nx = nb.nx
    x = _jacobian_property(nb, "x", lambda: _inverse_times_gravity_jacobian(nb, slice(nx, None)),
                           "d(M_ss^-1 G_s)/dq_s", nb.g)
    if x.holds:
        lam = np.linalg.eigvals(-np.array(x.evidence["jacobian"]))
        x = PropertyResult("x", True, {**x.evidence, "zero_dynamics_eigenvalues":
                                       _jsonable(np.concatenate([np.sqrt(lam + 0j), -np.sqrt(lam + 0j)])),
                                       "held": "q_x, the decoupled external coordinates (work-conjugate to the "
                                               "inputs), without acceleration",
                                       "note": "(zero dynamics with q_x held, not the output)"},
                           x.tolerance)
    return x


@register("xi", "M_ss^-1 M_sx non-zero at the origin", uses=("ix",))
def _shape_follows_external(nb: Neighbourhood) -> PropertyResult:
    """``max |M_ss⁻¹ M_sx|`` at the origin."""
    nx, ns = nb.nx, nb.ns
    if not (nb.results["ix"].holds and nx and ns):
        return _result("xi", False, {"headline": "formed", "formed": False}, RANK_TOL,
                       "M_ss^-1 M_sx cannot be formed (see (ix))" if not nb.results["ix"].holds
                       else "no external or no shape variables")
    M0 = nb.inertia[0]
    coupling = np.linalg.solve(M0[nx:, nx:], M0[nx:, :nx])
    norm = float(np.abs(coupling).max())
    return _result("xi", norm >= RANK_TOL, {"headline": "max_abs", "max_abs": norm, "M_ss_inv_M_sx": coupling},
                   RANK_TOL, "M_ss^-1 M_sx is zero at the origin: moving the external variables does not move the shape variables")


def _gain_units(nb: Neighbourhood) -> list[str]:
    """The unit of each row of K⁰ (shape per external acceleration), (n_s,) strings.

    Entry (i, j) is shape variable i [rad or m] per unit acceleration of external coordinate j, the
    coordinate work-conjugate to input j: an angle (a motor's) for an input in N·m, a length for
    one in N (see :attr:`System.input_units`).
    """
    system = nb.system
    ext = [f"{'m' if u == 'N' else 'rad'}/s^2 of q_x[{j}] (conjugate to input '{name}')"
           for j, (name, u) in enumerate(zip(system.coordinates.actuators, system.input_units))]
    rows = []
    for name in nb.shape_names:
        unit = "m" if system.is_length(name) else "rad"
        rows.append(f"{name} [{unit}] per " + ", ".join(ext))
    return rows

def _com_height_above_output(system: System) -> float:
    """Height [m] of the centre of mass of the bodies the shape variables move, above the output link, at the origin."""
    model, data = system.model, system.model.createData()
    ids = []
    for name in system.coordinates.shape_names:
        joint = name.split("[")[0]
        if model.existJointName(joint):
            ids.append(model.getJointId(joint))
    moved = {j for i in ids for j in model.subtrees[i]}
    # the moved bodies are whole subtrees: those of the moved joints whose parent does not move
    roots = [j for j in moved if model.parents[j] not in moved]
    # subtree masses and centres of mass (each in its joint's frame), then the output frame, at the origin
    pin.centerOfMass(model, data, system.configuration(np.zeros(system.n)), True)
    masses, coms, placements = data.mass, data.com, data.oMi
    mass = sum(masses[j] for j in roots)
    if not roots or mass <= 0:
        return float("nan")
    com = sum(masses[j] * placements[j].act(coms[j]) for j in roots) / mass
    output = pin.updateFramePlacement(model, data, system.output_frame).translation
    gravity = model.gravity.linear
    return float(-gravity @ (com - output)) / max(float(np.sqrt(gravity @ gravity)), 1e-300)


@register("hyperbolic", "zero dynamics hyperbolic, with an unstable rate lambda > 0", uses=("ix", "vii"))
def _hyperbolic(nb: Neighbourhood) -> PropertyResult:
    """Zero-dynamics rates λ of the output-form constraint at the origin (the stable inversion's).

    The rates are ``sqrt(eig(−A0⁻¹ G0))`` of :func:`shapeplan.model.output_form.output_linearization`
    (signed: negative when the eigenvalue is, i.e. an oscillation); the exact planner needs
    them all real and positive. The evidence adds the height of the shape-moved bodies'
    centre of mass above the output link.
    """
    system = nb.system
    height = _com_height_above_output(system)
    if not (nb.nx == nb.ns == nb.m > 0 and nb.results["ix"].holds and nb.results["vii"].holds):
        failing = [f"({pid})" for pid, ok in (("ii", nb.nx == nb.ns == nb.m > 0), ("vii", nb.results["vii"].holds),
                                               ("ix", nb.results["ix"].holds)) if not ok]
        see = failing[0] if len(failing) == 1 else ", ".join(failing[:-1]) + " and " + failing[-1]
        return _result("hyperbolic", False, {"headline": "formed", "formed": False, "com_height_m": height},
                       0.0, f"the zero dynamics cannot be formed (see {see})")
    try:
        lin = output_linearization(system)  # the planners' own, computed once per System
        mu = np.linalg.eigvals(-np.linalg.solve(lin.A0, lin.G0))
    except np.linalg.LinAlgError:
        return _result("hyperbolic", False, {"headline": "formed", "formed": False, "com_height_m": height}, 0.0,
                       f"the output (link '{system.output_link}') is not moved independently by the external "
                       "variables, or the output's zero dynamics are singular, so they cannot be formed")
    scale = max(float(np.abs(mu).max()), 1e-300)
    real = bool(np.all(np.abs(mu.imag) <= 1e-9 * scale))
    holds = real and bool(np.all(mu.real > 1e-9 * scale))
    evidence = {"headline": "rates", "rates": lin.rates, "rates_per_s": lin.rates, "eigenvalues": mu,
                "com_height_m": height, "held": f"the output (link '{system.output_link}') (no acceleration)",
                "note": f"per s (zero dynamics with the output, link '{system.output_link}', held)"}
    stable = mu.real < 0
    if np.isfinite(height) and height < 0:
        where = (f"the body hangs below the output link '{system.output_link}' (its centre of mass is "
                 f"{-height:.3g} m below it at the origin); ")
    else:
        where = ""
    if np.any(stable):
        omega = np.sqrt(-mu.real[stable])
        reason = (where + "its zero dynamics are not hyperbolic: no unstable rate, the shape oscillates at "
                  + ", ".join(f"{w:.3g}" for w in omega) + " rad/s about the origin instead, so the exact planner "
                  "(stable inversion) has no unique bounded solution to pick (the free oscillation is bounded too, and a "
                  "motion with content at that frequency resonates) — it needs a body balanced above its contact "
                  "(lambda > 0); use method='paper' (--method paper), which needs (i)–(viii) only")
    else:
        reason = (where + "its zero dynamics are not hyperbolic (eigenvalues "
                  + ", ".join(f"{complex(v):.3g}" for v in mu) + "): the exact planner (stable inversion) needs "
                  "real unstable rates lambda > 0")
    return _result("hyperbolic", holds, evidence, 0.0, reason)


#: The ids of the properties, in the order they are checked and reported.
from .plane import PLANE_PROPERTIES  # noqa: E402,F401  (the two-wheeler's, registered after these)

PROPERTY_IDS = tuple(REGISTRY)
#: Each property's title, by id.
PROPERTY_TITLES = {pid: p.title for pid, p in REGISTRY.items()}
#: The properties both planners rely on (METHOD.md §3–§4).
PLANNER_PROPERTIES = tuple(pid for pid in REGISTRY if pid in BASE_PROPERTIES)
