"""Where a free-root robot touches the ground: its free body, and the ball or wheels it stands on.

Published URDFs of balancing robots are rooted at the body (``base_link``, with mass, no
``world`` link; or ``world`` -floating-> body): the simulator gives the body six free DoF and
the ground holds it up. :func:`find_free_root` finds that body (and :func:`find_sliding_contact`
a world-rooted ball or wheel that only slides, its rolling hand-coded elsewhere); the contact
found here is what :mod:`shapeplan.model.ground` re-roots the file at.

The contact is the collision geometry lowest at the reference pose, which has every joint at 0
(or at its locked value) and the root where the file (or its floating joint) puts it, with
gravity along -z: a sphere on a spherical joint (or the root) is a ball; a horizontal cylinder,
or a sphere turned by a continuous joint (Gazebo's point-contact wheels), is a wheel. Wheels
with mesh collisions and a ROS ``base_footprint`` frame fixed to the body (on the ground, REP
120) take their radius from the axle's height above it. Otherwise the sidecar's ``[ground]``
table names the link, radius or kind; a radius alone (mesh collisions) stands the robot on the
child of its body-ball spherical joint or on its lowest wheel-joint axle (continuous, or
revolute with no limits or a whole turn). A ball may also turn on two revolute joints with
orthogonal axes through its centre (Gazebo's gimbal), under the body or carrying the body
above a root ball, each joint a drive.

What real files contain around the contact: coaxial cylinders that do not reach the ground
(hubs, gearbox housings, stators) are mass, not contact, while a second wheel of another radius
on its own joint is refused; two axles on the ground are a vehicle, not a balancing robot; a
radius read from a sidecar, a footprint or a plugin is weighed against the wheel's own inertia.
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Mapping

import numpy as np
import pinocchio as pin

from ..errors import ModelError, SpecError
from ..formatting import listing
from .cad_offsets import links_fixed_below
from .description import Description
from .spec import SPEC_SUFFIX, GroundSpec

__all__ = ["FreeRoot", "find_free_root", "find_sliding_contact", "wheel_like", "installed"]


#: A cylinder is a wheel when its axis is within this of horizontal (|a_z|; 1.5708 for pi/2 gives 4e-6).
HORIZONTAL_TOL = 1e-3


#: Geometry whose lowest point is within this of the lowest one touches the ground too [m].
CONTACT_TOL = 1e-4


#: A wheel's centre must lie within this of its joint's axis line [m].
AXLE_TOL = 1e-4


#: Another wheel is on the same axle when its centre is within AXLE_TOL + this * r of the axle line
#: and its radius within this * r (CAD exports place wheels a millimetre apart).
PARTNER_RTOL = 0.02


#: A revolute joint whose range is at least 2 pi less this [rad] can be a wheel's (exporters write +-3.14).
WHEEL_RANGE_TOL = 0.01


#: A coaxial cylinder on its own wheel joint at least this much smaller than the wheel is a hub, not a wheel.
WHEEL_RADIUS_SPREAD = 0.2


#: A dummy link between a ball's revolute joints is light when its mass is at most this * the ball's.
GIMBAL_MASS_RATIO = 0.05


@dataclass(frozen=True)
class FreeRoot:
    """The free body of a URDF and where the reference pose puts it.

    Attributes:
        link: The link that becomes the child of the lean joint(s) (the file's root link, or
            the child of a ``floating`` joint from ``world``).
        pose: Its placement in the world at the reference pose, shape (4, 4) [m].
        removed_links: The ``world`` link(s) dropped from the tree.
        removed_joints: The ``floating`` joint dropped from the tree.
        why: How the free root was recognised (for messages).
        slides: The prismatic joints from the world that the file moves a ball or wheel on, its
            rolling hand-coded elsewhere (:func:`find_sliding_contact`); removed with the world.
        driven_slides: Those of them with an effort limit (a force no balancing robot has).
    """

    link: str
    pose: np.ndarray
    removed_links: tuple[str, ...] = ()
    removed_joints: tuple[str, ...] = ()
    why: str = ""
    slides: tuple[str, ...] = ()
    driven_slides: tuple[str, ...] = ()


def _fixed_cluster(description: Description, link: str) -> list[str]:
    """``link`` and every link welded to it by fixed joints below it."""
    return links_fixed_below(description.joints.values(), link)


def find_free_root(description: Description) -> FreeRoot | None:
    """The free body of the URDF, or ``None`` when its root is fixed to the world.

    The root is free when its link (with the links fixed to it, e.g. a massless
    ``base_footprint`` over ``base_link``) carries mass and is not ``world``, or when a
    ``floating`` joint leaves it. A massless root with no floating joint (``world``, a static
    ``slideBar``) is the world.

    Raises:
        ModelError: Several floating joints leave the root, or the ``world`` link carries other
            links besides the floating body.
    """
    root = description.root
    cluster = _fixed_cluster(description, root)
    floating = [j for j in description.joints.values() if j.parent in cluster and j.type == "floating"]
    massive = [n for n in cluster if description.links[n].inertial is not None]
    if root != "world" and massive and not floating:
        what = f"root link '{root}' has mass" if root in massive else \
            f"root link '{root}' is fixed to link '{massive[0]}', which has mass"
        return FreeRoot(link=root, pose=np.eye(4), why=f"{what} and no joint to 'world'")
    if not floating:
        return None
    if len(floating) > 1:
        names = ", ".join(f"'{j.name}'" for j in floating)
        raise ModelError(f"floating joints {names} all leave the root: a robot on the ground has one free body",
                         path=description.path, element=f"joint '{floating[1].name}'", line=floating[1].line)
    joint = floating[0]
    others = [j for j in description.joints.values() if j.parent in cluster and j is not joint]
    if others or massive:
        what = f"joint '{others[0].name}'" if others else f"link '{massive[0]}' (with mass)"
        raise ModelError(f"floating joint '{joint.name}' makes '{joint.child}' a free body, but root link "
                         f"'{root}' also carries {what}; the world can carry nothing else",
                         path=description.path, element=f"joint '{joint.name}'", line=joint.line)
    return FreeRoot(link=joint.child, pose=_transform(joint.xyz, joint.rpy), removed_links=tuple(cluster),
                    removed_joints=(joint.name,), why=f"joint '{joint.name}' is floating")


def _sphere_or_cylinder(description: Description, link: str) -> tuple[str, float, np.ndarray, np.ndarray] | None:
    """``(kind, radius, centre, axis)`` of a link's first sphere or cylinder, in the link frame.

    Collisions first; a link without any collision is read from its visuals (a ball drawn but not
    collided, as MPC libraries write it).
    """
    el = next((e for e in _tree(description).findall("link") if e.get("name") == link), None)
    if el is None:
        return None
    for tag in ("collision", "visual") if el.find("collision") is None else ("collision",):
        for item in el.findall(tag):
            shape = item.find("geometry/sphere")
            if shape is None:
                shape = item.find("geometry/cylinder")
            if shape is None:
                continue
            who = f"link '{link}'"
            origin = item.find("origin")
            T = _transform(_numbers(origin, "xyz", 3, 0.0, who, description),
                           _numbers(origin, "rpy", 3, 0.0, who, description))
            radius = float(_numbers(shape, "radius", 1, 0.0, who, description)[0])
            return shape.tag, radius, T[:3, 3], T[:3, 2]
    return None


def find_sliding_contact(description: Description, ground: GroundSpec | None) -> FreeRoot | None:
    """A ball (or wheel) that the file only slides, its rolling hand-coded elsewhere; ``None`` when none.

    MPC libraries write ballbots world-rooted: ``world -P(x)-> -P(y)-> ball`` (mass and inertia
    given, a sphere that may be a visual only) ``-> yaw/pitch/roll revolutes -> body``, with
    efforts on the prismatic joints: the ball translates but never turns. Read literally that is
    a cart pushed at its centre. It is recognised when the sliding link's sphere (a horizontal
    cylinder across the one prismatic axis, for a wheel) has its centre one radius above the
    ground, or when ``[ground]`` says so; the prismatic joints and the world are then dropped
    and the link stands on the ground as a free root (:func:`reroot`), rolling without slip.

    Raises:
        ModelError: The pattern is there but the centre is not one radius above the ground and
            no ``[ground]`` says what it is.
    """
    root = description.root
    cluster = _fixed_cluster(description, root)
    if any(description.links[n].inertial is not None for n in cluster):
        return None
    slides, links, pose, T = [], list(cluster), None, np.eye(4)
    current = cluster
    while len(slides) < 2:
        out = [j for j in description.joints.values() if j.parent in current and j.type != "fixed"]
        if len(out) != 1 or out[0].type != "prismatic":
            break
        joint = out[0]
        T = T @ _transform(joint.xyz, joint.rpy)
        axis = T[:3, :3] @ np.asarray(joint.axis, dtype=float)
        if abs(axis[2]) > HORIZONTAL_TOL or any(abs(float(axis @ a)) > HORIZONTAL_TOL for _, a in slides):
            break
        slides.append((joint, axis))
        current = _fixed_cluster(description, joint.child)
        if any(description.links[n].inertial is not None for n in current):
            pose = T
            break
        links.extend(current)
    if pose is None or not slides:
        return None
    link = slides[-1][0].child
    found = _sphere_or_cylinder(description, link)
    given = ground is not None and (ground.link == link or (ground.link is None and ground.radius is not None))
    if found is None and not given:
        return None
    kind, radius, centre, shape_axis = found if found is not None else (ground.kind or "ball", ground.radius, np.zeros(3), np.zeros(3))
    kind = {"sphere": "ball", "cylinder": "wheel"}.get(kind, kind)
    if ground is not None and ground.radius is not None:
        radius = ground.radius
    world_axis = pose[:3, :3] @ shape_axis
    if kind == "ball" and len(slides) != 2 or kind == "wheel" and (
            len(slides) != 1 or abs(world_axis[2]) > HORIZONTAL_TOL or abs(float(world_axis @ slides[0][1])) > HORIZONTAL_TOL):
        return None
    height = float((pose[:3, :3] @ centre + pose[:3, 3])[2])
    names = ", ".join(f"'{j.name}'" for j, _ in slides)
    if not given and abs(height - radius) > max(AXLE_TOL, PARTNER_RTOL * radius):
        raise ModelError(f"link '{link}' ({kind}, radius {radius:.4g} m) slides on prismatic joint(s) {names} from "
                         f"the world, as files whose rolling is hand-coded elsewhere write a {kind}, but its centre is "
                         f"{height:.4g} m above the ground, not one radius: to roll it on the ground, add [ground] "
                         f"link = \"{link}\" to {_sidecar_name(description)}; to keep it a cart pushed along the "
                         f"ground, give it a box collision", path=description.path, element=f"link '{link}'")
    why = f"link '{link}' slides on prismatic joint(s) {names} from the world, its rolling not in the file"
    return FreeRoot(link=link, pose=pose, removed_links=tuple(links), removed_joints=tuple(j.name for j, _ in slides),
                    why=why, slides=tuple(j.name for j, _ in slides),
                    driven_slides=tuple(j.name for j, _ in slides if (j.effort or 0.0) > 0.0))


def _transform(xyz, rpy) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = pin.rpy.rpyToMatrix(*map(float, rpy))
    T[:3, 3] = np.asarray(xyz, dtype=float)
    return T


def _joint_motion(joint, value: float) -> np.ndarray:
    T = np.eye(4)
    if joint.type in ("revolute", "continuous"):
        T[:3, :3] = pin.AngleAxis(value, np.asarray(joint.axis, dtype=float)).matrix()
    elif joint.type == "prismatic":
        T[:3, 3] = value * np.asarray(joint.axis, dtype=float)
    return T


def _placements(description: Description, free: FreeRoot, locked: Mapping[str, float]) -> dict[str, np.ndarray]:
    """World placement (4, 4) of every link of the free body's tree at the reference pose."""
    out = {free.link: free.pose}
    stack = [free.link]
    while stack:
        parent = stack.pop()
        for j in description.joints.values():
            if j.parent == parent:
                out[j.child] = out[parent] @ _transform(j.xyz, j.rpy) @ _joint_motion(j, locked.get(j.name, 0.0))
                stack.append(j.child)
    return out


def _local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1]


def _tree(description: Description) -> ET.Element:
    """The file's XML as declared, without namespaces (Drake writes a default one)."""
    text = description.source_xml or description.xml
    root = ET.fromstring(text.encode("utf-8"))
    for el in root.iter():
        if isinstance(el.tag, str):
            el.tag = _local(el.tag)
            el.attrib = {_local(k): v for k, v in el.attrib.items()}
    return root


@dataclass(frozen=True)
class _Shape:
    """One collision geometry at the reference pose (world frame)."""

    link: str
    geometry: str  # sphere | cylinder | box | mesh | ...
    centre: np.ndarray
    axis: np.ndarray  # the cylinder's axis (local z), or the axis a sphere turns about; unit
    radius: float | None
    lowest: float | None  # world z of its lowest point [m]; None for a mesh
    on_joint: str | None = None  # a sphere turned by this continuous/revolute joint: a wheel (Gazebo's point contact)
    visual: bool = False  # read from a visual (a sliding ball drawn but not collided)

    @property
    def horizontal(self) -> bool:
        """A wheel: a cylinder, or a sphere on a 1-DoF joint, turning about a horizontal axis."""
        return (self.geometry == "cylinder" or self.on_joint is not None) and abs(self.axis[2]) < HORIZONTAL_TOL

    def fits(self, kind: str | None) -> bool:
        """Can roll as ``kind`` (``None``: as either)."""
        ball = self.geometry == "sphere" and self.on_joint is None
        return {"ball": ball, "wheel": self.horizontal}.get(kind, ball or self.horizontal)

    def describe(self) -> str:
        if self.on_joint is not None:
            return f"a collision sphere of link '{self.link}' turned by joint '{self.on_joint}'"
        if self.horizontal:
            return f"a horizontal collision cylinder of link '{self.link}'"
        if self.geometry == "cylinder":
            tilt = math.degrees(math.acos(min(1.0, abs(self.axis[2]))))
            return f"a collision cylinder of link '{self.link}' whose axis is {tilt:.3g} deg from vertical"
        return f"a collision {self.geometry} of link '{self.link}'"


def _numbers(el: ET.Element | None, attr: str, n: int, default: float, who: str, description: Description):
    if el is None or el.get(attr) is None:
        return np.full(n, default)
    try:
        values = np.array([float(v) for v in el.get(attr).split()])
    except ValueError:
        values = np.array([])
    if values.size != n or not np.all(np.isfinite(values)):
        raise ModelError(f"{who}: <{el.tag} {attr}=\"{el.get(attr)}\"> must be {n} finite number(s)",
                         path=description.path, element=who)
    return values


def _turning_joint(description: Description, link: str):
    """The first movable joint above ``link`` (through fixed joints), or ``None`` at the root."""
    parent = {j.child: j for j in description.joints.values()}
    joint = parent.get(link)
    while joint is not None and joint.type == "fixed":  # a tyre fixed to a hub
        joint = parent.get(joint.parent)
    return joint


def _gimbal_axis(joint, placements, centre: np.ndarray, radius: float, axes: list) -> np.ndarray | None:
    """The world axis of ``joint`` when it passes through the ball's centre orthogonally to ``axes``, else ``None``."""
    a = placements[joint.child][:3, :3] @ np.asarray(joint.axis, dtype=float)
    through = np.linalg.norm(np.cross(centre - placements[joint.child][:3, 3], a)) < AXLE_TOL + PARTNER_RTOL * radius
    if not through or any(abs(float(a @ b)) > HORIZONTAL_TOL for b in axes):
        return None
    return a


def _gimbal(description: Description, link: str, placements, centre: np.ndarray, radius: float) -> list:
    """The revolute joints that turn ball ``link`` like a spherical joint, top first (Gazebo's way).

    Gazebo has no spherical joint, so ballbots carry their ball on two (or three) revolute
    joints with orthogonal axes through its centre, linked by light dummy links (each at most
    :data:`GIMBAL_MASS_RATIO` of the ball's mass). Fewer than two such joints: ``[]``.
    """
    parent = {j.child: j for j in description.joints.values()}
    inertial = description.links[link].inertial
    light = GIMBAL_MASS_RATIO * (inertial.mass if inertial is not None else 0.0)
    chain, axes, below = [], [], link
    joint = parent.get(below)
    while joint is not None and len(chain) < 3:
        if joint.type != "fixed":
            if joint.type not in ("continuous", "revolute"):
                break
            a = _gimbal_axis(joint, placements, centre, radius, axes)
            if a is None:
                break
            chain.append(joint)
            axes.append(a)
        above = description.links[joint.parent].inertial
        if joint.parent not in placements or (above is not None and above.mass > light):
            break  # the body (or a heavy link): the gimbal ends here
        joint = parent.get(joint.parent)
    return chain[::-1] if len(chain) >= 2 else []


def _gimbal_above_root(description: Description, cluster, placements, centre: np.ndarray, radius: float) -> list:
    """The revolute joints that carry the body above a root ball like a spherical joint, ball side first.

    The mirror of :func:`_gimbal`: from the ball, one revolute joint at a time through light dummy
    links, orthogonal axes through the ball's centre, up to the first heavy link (the body).
    """
    masses = {n: (l.inertial.mass if l.inertial is not None else 0.0) for n, l in description.links.items()}
    light = GIMBAL_MASS_RATIO * sum(masses[n] for n in cluster)
    chain, axes, links = [], [], set(cluster)
    while len(chain) < 3:
        out = [j for j in description.joints.values() if j.parent in links and j.type != "fixed"]
        if len(out) != 1 or out[0].type not in ("continuous", "revolute"):
            break
        joint = out[0]
        a = _gimbal_axis(joint, placements, centre, radius, axes)
        if a is None:
            break
        chain.append(joint)
        axes.append(a)
        links = set(_fixed_cluster(description, joint.child))
        if sum(masses[n] for n in links) > light:
            break  # the body
    return chain if len(chain) >= 2 and sum(masses[n] for n in links) > light else []


def _shapes(description: Description, tree: ET.Element, placements: Mapping[str, np.ndarray]) -> list[_Shape]:
    shapes = []
    for link_el in tree.findall("link"):
        name = link_el.get("name")
        if name not in placements:
            continue
        for col in link_el.findall("collision"):
            who = f"link '{name}'"
            origin = col.find("origin")
            T = placements[name] @ _transform(_numbers(origin, "xyz", 3, 0.0, who, description),
                                              _numbers(origin, "rpy", 3, 0.0, who, description))
            geometry = col.find("geometry")
            shape = next(iter(geometry), None) if geometry is not None else None
            if shape is None:
                continue
            centre, R = T[:3, 3], T[:3, :3]
            axis = R[:, 2]
            kind, radius, lowest = shape.tag, None, None
            if kind == "sphere":
                radius = float(_numbers(shape, "radius", 1, 0.0, who, description)[0])
                lowest = centre[2] - radius
            elif kind == "cylinder":
                radius = float(_numbers(shape, "radius", 1, 0.0, who, description)[0])
                length = float(_numbers(shape, "length", 1, 0.0, who, description)[0])
                lowest = centre[2] - radius * math.sqrt(max(0.0, 1.0 - axis[2] ** 2)) - 0.5 * length * abs(axis[2])
            elif kind == "box":
                half = 0.5 * _numbers(shape, "size", 3, 0.0, who, description)
                lowest = centre[2] - float(np.abs(R[2]) @ half)
            if radius is not None and not radius > 0.0:
                raise ModelError(f"{who}: its collision {kind} has radius {radius:g}; it must be positive",
                                 path=description.path, element=who)
            on_joint = None
            joint = _turning_joint(description, name) if kind == "sphere" else None
            if joint is not None and joint.type in ("continuous", "revolute") \
                    and len(_gimbal(description, name, placements, centre, radius)) < 2:
                turn = placements[joint.child][:3, :3] @ np.asarray(joint.axis, dtype=float)
                arm = centre - placements[joint.child][:3, 3]
                if np.linalg.norm(np.cross(arm, turn)) < AXLE_TOL + PARTNER_RTOL * radius:  # centred: a wheel, not a foot
                    on_joint, axis = joint.name, turn
            shapes.append(_Shape(link=name, geometry=kind, centre=centre, axis=axis, radius=radius, lowest=lowest,
                                 on_joint=on_joint))
    return shapes


@dataclass(frozen=True)
class _Contact:
    kind: str
    links: tuple[str, ...]
    centre: np.ndarray  # world, at the reference pose (midpoint of coaxial wheels)
    radius: float
    axis: np.ndarray  # wheel: unit horizontal axle axis (heading = axis x z along the body's +x)
    source: str


def _sidecar_name(description: Description) -> str:
    """Where the user puts a sidecar: beside their URDF, or their own file (--spec) for an installed one."""
    if description.path is None:
        return f"the sidecar ({SPEC_SUFFIX})"
    name = description.path.name
    stem = name[: -len(".urdf")] if name.lower().endswith(".urdf") else description.path.stem
    if installed(description.path):
        return (f"a sidecar file of your own (say {stem}{SPEC_SUFFIX}) given with --spec FILE (spec= in Python): the "
                "URDF belongs to an installed package")
    return stem + SPEC_SUFFIX


def installed(path) -> bool:
    """Whether ``path`` lies in an installed package (site-packages, a cmeel prefix, the bundled robots) or a
    folder this user cannot write."""
    path = Path(path).resolve()
    parts = set(path.parts)
    if parts & {"site-packages", "dist-packages", "cmeel.prefix", "_robots"}:
        return True
    return not os.access(path.parent, os.W_OK)


def _add_ground_hint(description: Description) -> str:
    return (f'add [ground] link = "...", radius = ..., kind = "ball" | "wheel" to '
            f"{_sidecar_name(description)}{_plugin_hint(description)}")


def _plugin_hint(description: Description) -> str:
    """What a Gazebo plugin says about the wheels, each reading checked against the wheels' inertia.

    Plugin labels are sometimes wrong (a "diameter" that is a radius), so both readings of each
    number are weighed: a wheel of mass m and spin inertia I has a radius of at least sqrt(I / m)
    (all its mass on the rim), sqrt(2 I / m) for a uniform disc.
    """
    said, values = [], []
    for el in _tree(description).iter():
        tag = el.tag.lower().replace("_", "") if isinstance(el.tag, str) else ""
        if tag in ("wheelradius", "wheeldiameter") and (el.text or "").strip():
            said.append(f"{el.tag} {el.text.strip()}")
            try:
                values.append((float(el.text), tag == "wheeldiameter"))
            except ValueError:
                pass
    if not said:
        return ""
    hint = f" (the file's <gazebo> plugin says {', '.join(dict.fromkeys(said))} [m]"
    bound = _wheel_radius_bounds(description)
    if bound is None or not values:
        return hint + "; no wheel inertia to check it against)"
    least, disc = bound
    readings = []
    for value, diameter in dict.fromkeys(values):
        for radius, how in ((value / 2, "as a diameter") if diameter else (value, "as a radius"),
                            (value, "as a radius, mislabelled") if diameter else (value / 2, "as a diameter, mislabelled")):
            verdict = "fits" if radius >= least * (1 - 1e-9) else "is too small"
            readings.append(f"{how}: radius {radius:.4g} m {verdict}")
    return (hint + f"; the wheels' spin inertia needs a radius of at least {least:.4g} m, a uniform disc's would be "
            f"{disc:.4g} m: {'; '.join(readings)})")


def _wheel_radius_bounds(description: Description) -> tuple[float, float] | None:
    """``(sqrt(I/m), sqrt(2 I/m))`` [m] of the heaviest wheel-joint child about its joint's axis, or ``None``."""
    best = None
    for j in description.joints.values():
        link = description.links.get(j.child)
        if not wheel_like(j) or link is None or link.inertial is None:
            continue
        inertial = link.inertial
        R = pin.rpy.rpyToMatrix(*map(float, inertial.rpy))
        axis = np.asarray(j.axis, dtype=float)
        spin = float(axis @ R @ inertial.inertia @ R.T @ axis)
        if best is None or inertial.mass > best[0]:
            best = (inertial.mass, spin)
    if best is None or not best[1] > 0.0:
        return None
    mass, spin = best
    return math.sqrt(spin / mass), math.sqrt(2.0 * spin / mass)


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


def _bolted_hint(free: FreeRoot) -> str:
    return (f'; if the robot is bolted to the world instead, add <link name="world"/> and a fixed joint '
            f"from it to '{free.link}'")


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
        how = "touches it too" if any(s is t for t in touching) else f"is {s.lowest - lowest.lowest:.4g} m above it"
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
    return _Contact("wheel", tuple(links), np.mean(centres, axis=0), radius, axis, source)


def wheel_like(joint) -> bool:
    """Can ``joint`` be a wheel's: continuous, or revolute with limits rolling would not respect.

    Exporters write wheels as ``revolute`` with no limits, an empty ``[0, 0]`` range, +-2 pi or
    +-62832 rad; a leg joint's range is well inside one turn.
    """
    if joint.type == "continuous":
        return True
    if joint.type != "revolute":
        return False
    if joint.lower is None or joint.upper is None or joint.lower == joint.upper == 0.0:
        return True
    return joint.upper - joint.lower >= 2.0 * math.pi - WHEEL_RANGE_TOL


def _other_wheel(description: Description, shape: _Shape, wheel: _Shape) -> bool:
    """Is coaxial ``shape``, above the ground, a second wheel (of another radius) rather than a hub?

    A hub, gearbox housing or stator is fixed to the leg or turns with the wheel; a second wheel
    turns on a wheel joint of its own and is about as large (at least ``1 - WHEEL_RADIUS_SPREAD``
    of the wheel's radius).
    """
    joint = _turning_joint(description, shape.link)
    if joint is None or not wheel_like(joint) or joint is _turning_joint(description, wheel.link):
        return False
    return shape.radius >= (1.0 - WHEEL_RADIUS_SPREAD) * wheel.radius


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
                    source)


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
    return _Contact("wheel", tuple(links), np.mean(centres, axis=0), ground.radius, axis, source)


def _slid_shape(description: Description, free: FreeRoot, ground: GroundSpec | None) -> _Shape:
    """The sliding link's sphere or cylinder from its visuals (no collision), or ``[ground] radius`` at its frame."""
    found = _sphere_or_cylinder(description, free.link)
    if found is None:
        kind, radius, centre, axis = "sphere", ground.radius, np.zeros(3), np.array([0.0, 0.0, 1.0])
    else:
        kind, radius, centre, axis = found
    if ground is not None and ground.radius is not None:
        radius = ground.radius
    centre = free.pose[:3, :3] @ centre + free.pose[:3, 3]
    axis = free.pose[:3, :3] @ axis
    lowest = centre[2] - radius if kind == "sphere" else centre[2] - radius * math.sqrt(max(0.0, 1.0 - axis[2] ** 2))
    return _Shape(link=free.link, geometry=kind, centre=centre, axis=axis, radius=radius, lowest=lowest,
                  visual=found is not None)
