"""The collision geometry at the reference pose, and which of it can roll on the ground.

A sphere on a spherical joint (or the root) is a ball; a horizontal cylinder, or a sphere
turned by a continuous joint (Gazebo's point-contact wheels), is a wheel; :func:`wheel_like`
says which joints can turn a wheel. A ball may also turn on two revolute joints with
orthogonal axes through its centre (Gazebo's gimbal), under the body or carrying the body
above a root ball, each joint a drive. The tolerances below say how far from exact a CAD
export may be.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from ..errors import ModelError
from .free_root import _fixed_cluster, _transform
from .parsed_urdf import Description

__all__ = ["HORIZONTAL_TOL", "CONTACT_TOL", "AXLE_TOL", "PARTNER_RTOL", "WHEEL_RANGE_TOL", "WHEEL_RADIUS_SPREAD",
           "GIMBAL_MASS_RATIO", "wheel_like"]


#: A cylinder is a wheel when its axis is within this of horizontal (``|a_z|``; 1.5708 for pi/2 gives 4e-6).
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
