"""Where a free-root robot touches the ground: its free body, and the ball or wheels it stands on.

:func:`find_free_root` finds the free body (:mod:`.free_root`), and :func:`find_sliding_contact`
a world-rooted ball or wheel that only slides, its rolling hand-coded elsewhere
(:mod:`.sliding_contact`); the contact chosen here, among the shapes that can roll
(:mod:`.contact_shapes`), is what :mod:`shapeplan.model.ground` re-roots the file at. What an
error tells the user to do is in :mod:`.contact_hints`.

The contact is the collision geometry lowest at the reference pose: a ball, or a wheel with
its coaxial partners. Wheels with mesh collisions and a ROS ``base_footprint`` frame fixed to
the body (on the ground, REP 120) take their radius from the axle's height above it. Otherwise
the sidecar's ``[ground]`` table names the link, radius or kind; a radius alone (mesh
collisions) stands the robot on the child of its body-ball spherical joint or on its lowest
wheel-joint axle (continuous, or revolute with no limits or a whole turn).

What real files contain around the contact: coaxial cylinders that do not reach the ground
(hubs, gearbox housings, stators) are mass, not contact, while a second wheel of another radius
on its own joint is refused; two axles on the ground are a vehicle, not a balancing robot; a
radius read from a sidecar, a footprint or a plugin is weighed against the wheel's own inertia.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import pinocchio as pin

from ..errors import ModelError, SpecError
from ..formatting import listing
from .contact_hints import _add_ground_hint, _bolted_hint, _sidecar_name, installed
from .contact_shapes import (
    AXLE_TOL,
    CONTACT_TOL,
    HORIZONTAL_TOL,
    PARTNER_RTOL,
    _other_wheel,
    _Shape,
    _tree,
    _turning_joint,
    wheel_like,
)
from .free_root import FreeRoot, _fixed_cluster, find_free_root
from .parsed_urdf import Description
from .sliding_contact import find_sliding_contact
from .spec import GroundSpec

# Also read from here by shapeplan.model.ground, which re-roots the file at the contact: the
# reference pose and the shapes on it.
from .contact_shapes import _gimbal, _gimbal_above_root, _shapes  # noqa: F401
from .free_root import _placements, _transform  # noqa: F401
from .sliding_contact import _slid_shape  # noqa: F401

__all__ = ["FreeRoot", "find_free_root", "find_sliding_contact", "wheel_like", "installed"]


@dataclass(frozen=True)
class _Contact:
    kind: str
    links: tuple[str, ...]
    centre: np.ndarray  # world, at the reference pose (midpoint of coaxial wheels)
    radius: float
    axis: np.ndarray  # wheel: unit horizontal axle axis (heading = axis x z along the body's +x)
    source: str
    centres: tuple[np.ndarray, ...] = ()  # each link's contact centre (its tyre's mid-plane on the axle), world


def _check_radius(description: Description, contact: _Contact, placements, warnings: list[str]) -> None:
    """Warn when the contact's radius is smaller than its inertia allows (I <= m r^2 for a wheel, 2/3 m r^2 for a ball).

    A radius from a plugin parameter, a footprint height or a sidecar is a number nobody
    measured on the wheel; its own inertia is the check that catches a diameter read as a radius.
    """
    r = contact.radius
    for link in contact.links:
        inertial = description.links[link].inertial
        if inertial is None:
            continue
        world = placements[link][:3, :3] @ pin.rpy.rpyToMatrix(*map(float, inertial.rpy))
        I = world @ inertial.inertia @ world.T
        if contact.kind == "wheel":
            spin, most, shape = float(contact.axis @ I @ contact.axis), inertial.mass * r * r, "wheel (its mass on the rim)"
        else:
            spin, most, shape = float(np.linalg.eigvalsh(I).max()), 2.0 / 3.0 * inertial.mass * r * r, "ball (a thin shell)"
        if spin > most * (1.0 + 1e-6):
            need = math.sqrt(spin / inertial.mass) if contact.kind == "wheel" else math.sqrt(1.5 * spin / inertial.mass)
            warnings.append(f"{contact.kind} '{link}': its spin inertia {spin:.4g} kg m^2 is more than any {shape} of "
                            f"mass {inertial.mass:.4g} kg and radius {r:.4g} m can have ({most:.4g} kg m^2); the radius "
                            f"({contact.source}) is too small (at least {need:.4g} m: a diameter read as a radius?) "
                            "or the inertia is wrong")


def _find_contact(description: Description, shapes: list[_Shape], placements, ground: GroundSpec | None,
                  free: FreeRoot) -> _Contact:
    spec_path = ground.path if ground is not None else None
    if ground is not None and ground.link is not None:
        if ground.link not in placements:
            raise SpecError(f"[ground] link '{ground.link}' is not a link of the free body '{free.link}'; "
                            f"links: {listing(placements)}", path=spec_path, element="[ground] link")
        candidates = [s for s in shapes if s.link == ground.link]
    else:
        candidates = shapes
    kind = ground.kind if ground is not None else None
    known = [s for s in candidates if s.lowest is not None]
    if ground is not None and ground.link is not None:
        usable = [s for s in known if s.fits(kind)]
        if usable:
            return _contact_from(description, min(usable, key=lambda s: s.lowest), shapes, placements, ground)
        return _contact_from_link(description, ground, placements, free)
    footprint = _footprint_contact(description, free, placements) if kind != "ball" else None
    if footprint is not None and not any(s.link in footprint.links and s.fits(kind) for s in known):
        return footprint  # wheels without a usable collision (meshes): their radius from the footprint
    if ground is not None and ground.radius is not None and not any(s.fits(kind) for s in known):
        # [ground] radius alone, the ball or wheels drawn from meshes (CAD exports): the child of the
        # body-ball spherical joint, or the lowest axle
        balls = [j for j in description.joints.values() if j.type == "spherical" and j.child in placements]
        if balls and kind != "wheel":
            centre = placements[balls[0].child][:3, 3]
            return _Contact("ball", (balls[0].child,), centre, ground.radius, np.zeros(3),
                            f"child of spherical joint '{balls[0].name}'; sidecar [ground] radius")
        axle = _axle_contact(description, placements, ground.radius,
                             "lowest wheel-joint axle; sidecar [ground] radius") if kind != "ball" else None
        if axle is not None:
            return axle
    if not known:
        hint = _add_ground_hint(description)
        have = sorted({s.link for s in shapes})
        with_mesh = f" (links with mesh-only collisions: {listing(have)})" if have else " (the file has no <collision>)"
        if ground is not None and ground.radius is not None:
            given = ", ".join(f"{k} = {getattr(ground, k)!r}" for k in ("radius", "kind") if getattr(ground, k) is not None)
            raise SpecError(f"the robot stands on the ground ({free.why}) and [ground] {given} was read, but no "
                            f"collision sphere or horizontal cylinder is in the file{with_mesh}, no spherical joint "
                            "carries a ball and no wheel joint (continuous, or revolute with no limits or a whole "
                            "turn) has a horizontal axis; name the contact link: add link = \"...\" to [ground]",
                            path=spec_path, element="[ground]")
        raise ModelError(f"the robot stands on the ground ({free.why}), but no collision sphere or horizontal "
                         f"cylinder found to stand on{with_mesh}; {hint}{_bolted_hint(free)}", path=description.path)
    if ground is not None and ground.kind is not None:  # [ground] kind alone: the lowest of that kind
        known = [s for s in known if s.fits(kind)]
        if not known:
            shape = "sphere" if ground.kind == "ball" else "horizontal cylinder"
            raise SpecError(f"[ground] kind = '{ground.kind}', but the free body '{free.link}' has no collision "
                            f"{shape}; add link = \"...\" and radius = ... to [ground]", path=spec_path,
                            element="[ground] kind")
    lowest = min(known, key=lambda s: s.lowest)
    if not lowest.fits(kind):
        why = "not a wheel: a wheel's axis is horizontal" if lowest.geometry in ("cylinder", "sphere") else \
            "only a sphere (ball) or a horizontal cylinder (wheel) can roll on the ground"
        meshes = sorted({s.link for s in shapes if s.lowest is None})
        also = f"; links with mesh collisions, whose shape is not read: {listing(meshes)}" if meshes else ""
        raise ModelError(f"the robot stands on the ground ({free.why}); the lowest collision geometry is "
                         f"{lowest.describe()} ({why}{also}); no collision sphere or horizontal cylinder "
                         f"found lowest; {_add_ground_hint(description)}{_bolted_hint(free)}", path=description.path,
                         element=f"link '{lowest.link}'")
    return _contact_from(description, lowest, shapes, placements, ground)


def _wheel_axis(description: Description, link: str, placements,
                shape_axis: np.ndarray | None) -> tuple[np.ndarray, str | None]:
    """The world axis of the joint that turns wheel ``link``, and that joint's name.

    A wheel that is (fixed to) the free root turns with the whole robot: its axis is the
    cylinder's and there is no joint (``None``).
    """
    joint = _turning_joint(description, link)
    if shape_axis is not None and (joint is None or joint.type == "floating"):
        _refuse_locked_wheel(description, link)
        return shape_axis, None
    if joint is None or joint.type not in ("continuous", "revolute"):
        _refuse_locked_wheel(description, link)
        raise ModelError(f"wheel link '{link}' is not turned by a continuous or revolute joint, so it cannot roll; "
                         "put it on a continuous joint", path=description.path, element=f"link '{link}'")
    axis = placements[joint.child][:3, :3] @ np.asarray(joint.axis, dtype=float)
    if shape_axis is not None and np.linalg.norm(np.cross(axis, shape_axis)) > HORIZONTAL_TOL:
        raise ModelError(f"joint '{joint.name}' turns wheel '{link}' about {np.round(axis, 6).tolist()}, not about "
                         f"its cylinder's axis {np.round(shape_axis, 6).tolist()}; the wheel cannot roll",
                         path=description.path, element=f"joint '{joint.name}'", line=joint.line)
    return axis, joint.name


def _refuse_locked_wheel(description: Description, link: str) -> None:
    """A wheel whose turning joints were all locked (written fixed by :func:`_locked_as_fixed`) is named as such."""
    declared = {el.get("name"): el.get("type") for el in _tree(description) if el.tag == "joint"}
    parent = {j.child: j for j in description.joints.values()}
    joint, held = parent.get(link), []
    while joint is not None and joint.type == "fixed":
        if declared.get(joint.name) in ("continuous", "revolute"):
            held.append(joint)
        joint = parent.get(joint.parent)
    if held:
        names = ", ".join(f"'{j.name}'" for j in held)
        raise ModelError(f"wheel link '{link}' turns only on locked joint(s) {names}; a wheel on the ground must "
                         f"turn: leave its motor joint unlocked", path=description.path,
                         element=f"joint '{held[0].name}'", line=held[0].line)


def _on_axle(description: Description, shape: _Shape, placements) -> np.ndarray:
    """The wheel's centre on its joint's axis line (CAD exports put a cylinder a little off it)."""
    axis, joint = _wheel_axis(description, shape.link, placements, shape.axis)
    if joint is None:
        return shape.centre
    origin = placements[description.joints[joint].child][:3, 3]
    centre = origin + axis * float(axis @ (shape.centre - origin))
    off = float(np.linalg.norm(shape.centre - centre))
    if off > AXLE_TOL + PARTNER_RTOL * shape.radius:
        raise ModelError(f"the collision cylinder of wheel '{shape.link}' is {off:.4g} m off the axis of joint "
                         f"'{joint}' that turns it; the wheel cannot roll about that axis",
                         path=description.path, element=f"joint '{joint}'")
    return centre


def _contact_from(description, lowest: _Shape, shapes, placements, ground: GroundSpec | None) -> _Contact:
    radius = ground.radius if ground is not None and ground.radius is not None else lowest.radius
    source = f"{'visual' if lowest.visual else 'collision'} {lowest.geometry} of link '{lowest.link}'"
    if ground is not None and (ground.link or ground.radius or ground.kind):
        given = ", ".join(k for k in ("link", "radius", "kind") if getattr(ground, k) is not None)
        source += f"; sidecar [ground] {given}"
    touching = [s for s in shapes if s.lowest is not None and s.lowest <= lowest.lowest + CONTACT_TOL
                and s is not lowest and s.link != lowest.link]
    if lowest.fits("ball"):
        if touching and (ground is None or ground.link is None):
            links = ", ".join(dict.fromkeys(f"'{s.link}'" for s in [lowest, *touching]))
            raise ModelError(f"several collision geometries touch the ground (links {links}); shapeplan models "
                             f"robots balancing on one ball or one axle, not legs or casters; "
                             f"{_add_ground_hint(description)}", path=description.path,
                             element=f"link '{touching[0].link}'")
        return _Contact("ball", (lowest.link,), lowest.centre, radius, np.zeros(3), source)
    axis, _ = _wheel_axis(description, lowest.link, placements, lowest.axis)
    # coaxial partners: wheels on the same axle line, even a little higher (CAD exports differ by a mm)
    reach = AXLE_TOL + PARTNER_RTOL * lowest.radius
    links, centres = [lowest.link], [_on_axle(description, lowest, placements)]
    hubs = []  # coaxial cylinders that do not reach the ground: hubs, gearbox housings, stators
    for s in shapes:
        if s.link in links or not s.horizontal or np.linalg.norm(np.cross(s.axis, axis)) >= HORIZONTAL_TOL:
            continue
        if np.linalg.norm(np.cross(s.centre - lowest.centre, axis)) >= reach:
            continue
        if s.lowest > lowest.lowest + reach and not _other_wheel(description, s, lowest):
            hubs.append(s)  # only what reaches the ground is a wheel
            continue
        # radii that differ: one radius for both only when [ground] gives it
        same_radius = abs(s.radius - lowest.radius) <= PARTNER_RTOL * lowest.radius or \
            (ground is not None and ground.radius is not None)
        if same_radius:
            links.append(s.link)
            centres.append(_on_axle(description, s, placements))
    hub_ids = {id(s) for s in hubs}
    # a wheel's twin parallel to the axle within a radius of the ground: one of a pair put off the axle
    # (legs locked unalike, say); standing on one of them would fall sideways, which the model cannot say
    near = [s for s in shapes if s.link not in links and s.horizontal and s.lowest < lowest.lowest + lowest.radius
            and np.linalg.norm(np.cross(s.axis, axis)) < HORIZONTAL_TOL and id(s) not in hub_ids
            and _other_wheel(description, s, lowest)]
    for s in touching + near:
        if s.link in links or id(s) in hub_ids or (ground is not None and ground.link is not None):
            continue  # with [ground] link the user chose the axle; other contacts are theirs to judge
        off_axle = np.linalg.norm(np.cross(s.centre - lowest.centre, axis))
        if off_axle < reach and s.radius is not None:
            raise ModelError(f"wheels '{lowest.link}' and '{s.link}' are on one axle but their radii differ "
                             f"({lowest.radius:.4g} m and {s.radius:.4g} m, more than {PARTNER_RTOL:.0%}); give "
                             f"[ground] radius = ... in {_sidecar_name(description)} to roll both on one radius",
                             path=description.path, element=f"link '{s.link}'")
        parallel = s.horizontal and np.linalg.norm(np.cross(s.axis, axis)) < HORIZONTAL_TOL
        if parallel and s.lowest <= lowest.lowest + reach and off_axle > max(lowest.radius, s.radius):
            raise ModelError(f"wheels '{lowest.link}' and '{s.link}' both stand on the ground, on two axles "
                             f"{off_axle:.4g} m apart: a vehicle on two axles stands by itself and does not balance, "
                             "so it is not a robot shapeplan plans for (one ball, or one axle). To plan for a cart "
                             "that carries a pendulum, model the cart as a cart-pole's: root the file at "
                             '<link name="world"/> with a prismatic joint along its heading to the chassis, and '
                             "drop the wheels' collisions", path=description.path, element=f"link '{s.link}'")
        touches = any(s is t for t in touching)
        if touches and not s.horizontal:  # a sphere or a box beside the axle on the floor: a caster or a skid
            raise ModelError(f"wheel '{lowest.link}' and {s.describe()} both touch the ground, {off_axle:.4g} m off "
                             f"the axle: a caster or a skid, on which the robot stands by itself and does not balance, "
                             "so it is not a robot shapeplan plans for (one ball, or one axle). If it is a kickstand "
                             "that touches only when the robot leans, put it above the floor in the file, or "
                             f"{_add_ground_hint(description)}", path=description.path, element=f"link '{s.link}'")
        how = "touches it too" if touches else f"is {s.lowest - lowest.lowest:.4g} m above it"
        raise ModelError(f"wheel '{lowest.link}' touches the ground and {s.describe()} {how}, but they are not "
                         f"coaxial ({off_axle:.4g} m off the axle of '{lowest.link}'); shapeplan models robots "
                         f"balancing on one axle (lock legs alike); {_add_ground_hint(description)}",
                         path=description.path, element=f"link '{s.link}'")
    if len(links) > 1:
        source = source.replace(f"collision cylinder of link '{lowest.link}'",
                                "collision cylinders of links " + ", ".join(f"'{n}'" for n in links))
    hubs = [s for s in hubs if s.link not in links]
    if hubs:
        source += "; coaxial cylinders of links " + ", ".join(dict.fromkeys(f"'{s.link}'" for s in hubs)) + \
            " do not reach the ground (hubs, housings): mass, not contact"
    return _Contact("wheel", tuple(links), np.mean(centres, axis=0), radius, axis, source, tuple(centres))


def _lowest_axle(description: Description, placements) -> tuple[tuple, list[tuple]] | None:
    """The lowest horizontal wheel-joint axle and every such wheel: ``(lowest, all)`` of ``(link, centre, axis)``.

    Wheel joints are those :func:`wheel_like` says; without any, the revolute joints with no
    movable joint below them (the last joint of each leg).
    """
    joints = [j for j in description.joints.values() if wheel_like(j)] or \
        [j for j in description.joints.values() if j.type == "revolute"
         and not any(k.parent in _fixed_cluster(description, j.child) and k.movable for k in description.joints.values())]
    wheels = []
    for j in joints:
        if j.child in placements:
            a = placements[j.child][:3, :3] @ np.asarray(j.axis, dtype=float)
            if abs(a[2]) < HORIZONTAL_TOL:
                wheels.append((j.child, placements[j.child][:3, 3], a))
    if not wheels:
        return None
    return min(wheels, key=lambda w: w[1][2]), wheels


def _axle_contact(description: Description, placements, radius: float, source: str) -> _Contact | None:
    """Wheels with no usable collision (meshes): the lowest wheel-joint axle, ``radius`` [m] given."""
    found = _lowest_axle(description, placements)
    if found is None:
        return None
    first, wheels = found
    axle = [w for w in wheels if np.linalg.norm(np.cross(w[2], first[2])) < HORIZONTAL_TOL
            and np.linalg.norm(np.cross(w[1] - first[1], first[2])) < AXLE_TOL + PARTNER_RTOL * radius]
    return _Contact("wheel", tuple(w[0] for w in axle), np.mean([w[1] for w in axle], axis=0), radius, first[2],
                    source, tuple(w[1] for w in axle))


def _footprint_contact(description: Description, free: FreeRoot, placements) -> _Contact | None:
    """Wheels with no usable collision, and a ROS ``base_footprint`` frame fixed to the body.

    ROS puts a massless ``base_footprint`` frame on the ground (REP 120), as the root or fixed
    below the body, so the height of the lowest horizontal wheel-joint axle above it is
    the wheel radius.
    """
    prints = [n for n in _fixed_cluster(description, free.link)
              if "footprint" in n.lower() and description.links[n].inertial is None]
    if not prints:
        return None
    root = prints[0]
    found = _lowest_axle(description, placements)
    if found is None:
        return None
    radius = float(found[0][1][2] - placements[root][2, 3])
    if not radius > 0.0:
        return None
    return _axle_contact(description, placements, radius,
                         f"axle height above '{root}' (ROS puts base_footprint on the ground)")


def _contact_from_link(description, ground: GroundSpec, placements, free: FreeRoot) -> _Contact:
    """[ground] link with no usable sphere/cylinder (a mesh): centre at the link frame, radius and kind given."""
    footprint = _footprint_contact(description, free, placements)
    if ground.radius is None and ground.kind != "ball" and footprint is not None and ground.link in footprint.links:
        return replace(footprint, source=footprint.source + "; sidecar [ground] link")
    missing = [k for k in ("radius", "kind") if getattr(ground, k) is None]
    if missing:
        raise SpecError(f"[ground] link '{ground.link}' has no collision sphere or horizontal cylinder to take "
                        f"the {' and '.join(missing)} from; add {', '.join(f'{k} = ...' for k in missing)} "
                        f"to [ground]", path=ground.path, element="[ground]")
    centre = placements[ground.link][:3, 3]
    source = "sidecar [ground] link, radius, kind (centre at the link's frame)"
    if ground.kind == "ball":
        return _Contact("ball", (ground.link,), centre, ground.radius, np.zeros(3), source)
    axis, joint = _wheel_axis(description, ground.link, placements, None)
    links, centres = [ground.link], [centre]
    for j in description.joints.values():  # coaxial partners: other wheels on the same axle line
        if j.child == ground.link or j.type not in ("continuous", "revolute") or j.child not in placements:
            continue
        p = placements[j.child][:3, 3]
        a = placements[j.child][:3, :3] @ np.asarray(j.axis, dtype=float)
        if np.linalg.norm(np.cross(a, axis)) < HORIZONTAL_TOL and np.linalg.norm(np.cross(p - centre, axis)) < AXLE_TOL:
            links.append(j.child)
            centres.append(p)
    return _Contact("wheel", tuple(links), np.mean(centres, axis=0), ground.radius, axis, source, tuple(centres))
