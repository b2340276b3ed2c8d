"""A free root stands on the ground: the URDF re-rooted at its contact (found by :mod:`shapeplan.model.contact`).

shapeplan plans on a world-rooted tree, so :func:`reroot` writes one:

* **ball** (the contact is a collision sphere): ``world -P(x)-> -P(y)-> centre`` at height
  ``r``, ``centre -lean_y(R,y)-> -lean_x(R,x)-> body`` (the file's root link, with its whole
  subtree) and ``centre -R(y)-> -R(x)-> ball`` with the rolling couplings
  ``ball_ry = x / r``, ``ball_rx = -y / r`` (absolute ball angles, no spin about the vertical),
  exactly as ``robots/ballbot/ballbot.urdf``. The joint between body and ball (a pybullet
  ``spherical`` joint) is removed; named in ``--actuated`` it is the ball drive, one input
  about each horizontal axis acting between ball and body.
* **wheel(s)** (horizontal collision cylinders on one axle): ``world -P(h)-> axle centre`` at
  height ``r``, heading ``h = a x z`` for the axle axis ``a``, ``axle -lean(R about a)-> body``.
  The wheel joints stay where the file puts them, under the body, so each follows two leaders:
  ``theta_j = s_j (x / r - lean)`` with ``s_j = +-1`` from the joint's axis. Coaxial wheels act
  as one: their motors are summed into one input (a unit input is a unit total torque about
  ``a``) and yaw is not modelled.

A ball or wheel that is itself the root (a pendulum-driven sphere, a unicycle) rolls with what
hangs from it, with no lean joint; a ball or wheel the file only slides rolls, driven between it
and the body. Joints between body and contact (a wheeled biped's hips and knees) must be locked:
on the ground the robot closes a loop through them, and one error names them all. Locked joints
are welds past the reference pose: a wheel behind a locked gearbox joint turns on the motor
joint above it. Wheels on ``revolute`` joints are written continuous (rolling turns them past
any limit), and what a CAD export's rounding leaves on a wheel or ball is put back on its axis
(:mod:`shapeplan.model.cad_offsets`). Every link, visual and collision of the file is kept as
written; only the joints between world, body and contact change: the generated joints end in
massless frames at the contact centre, and the file's links hang from them by fixed joints. The
re-rooted tree is written to text once and validated as a tree (:func:`~shapeplan.model.description.validate_tree`),
never parsed back; its :class:`~shapeplan.model.parsed_urdf.Description` then goes through the ordinary
loading pipeline.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field, replace
from typing import Iterable, Mapping

import numpy as np
import pinocchio as pin

from ..errors import ModelError, SpecError
from .cad_offsets import fmt as _fmt, inertia_about_axis, isotropic_ball, links_fixed_below, mass_on_axis, \
    snap_axes
from .contact import (  # the free root and its contact, found there
    FreeRoot, HORIZONTAL_TOL, _Contact, _check_radius, _find_contact, _fixed_cluster, _gimbal,
    _gimbal_above_root, _placements, _shapes, _sidecar_name, _slid_shape, _transform, _tree, _wheel_axis,
    find_free_root, find_sliding_contact, wheel_like,
)
from .description import Description, validate_tree
from .model_info import GroundContact
from .spec import Actuator, Coupling, GroundSpec

__all__ = ["FreeRoot", "Rerooted", "find_free_root", "find_sliding_contact", "reroot", "wheel_like"]


#: Limits written on the generated joints: ground translations [m], leans [rad], ball angles [rad].
_GROUND_LIMIT, _LEAN_LIMIT, _BALL_LIMIT = 100.0, 0.5 * math.pi, 1.0e6


@dataclass(frozen=True)
class Rerooted:
    """A free-root URDF re-rooted at its ground contact.

    Attributes:
        description: The world-rooted URDF, validated (every link, visual and collision of the file
            kept; its ``source_xml`` the text written once from the tree, its warnings the re-rooted
            tree's own).
        couplings: The rolling couplings (one leader for a ball, two for a wheel joint).
        output_link: The contact body's centre (ball centre, axle centre).
        contact: The ground contact, for :class:`~shapeplan.model.model_info.ModelInfo`.
        warnings: One line for each modelling decision a user should know.
        drive_joints: Joints of the file that are motors only through the ground model (the
            body-ball joint, the wheel joints); see :meth:`drive_actuators`.
        transmitted: Drive joints whose ``<transmission>`` was removed with the joint (a
            body-ball joint): they are motors unless ``--actuated`` says otherwise.
        ball_drive: Drive joint -> the inputs it makes: the two of a body-ball spherical joint
            (about y, then x), one for each revolute joint of a ball's gimbal, or the one of the
            joint between a sliding wheel and its body.
        removed_joints: Joints of the file the ground model replaces (floating, body-ball).
        wheel_signs: Wheel joint -> +-1, its axis along or against the axle axis.
        wheel_contact_offsets: Wheel joint -> its tyre's contact along the axle axis from the axle
            centre [m] (the lean joint's axis; the contact centre is the output link's origin).
        drive_limits: Input name -> its rating [N m] where the removed drive joint's ``<limit effort>``
            gives one (a gimbal's revolute joints).
        generated_joints: Movable joints the ground model adds (ground translation, lean, ball
            rotation): not the file's, so never offered for locking.
    """

    description: Description
    couplings: tuple[Coupling, ...]
    output_link: str
    contact: GroundContact
    warnings: tuple[str, ...] = ()
    drive_joints: tuple[str, ...] = ()
    transmitted: tuple[str, ...] = ()
    ball_drive: dict[str, tuple[Actuator, ...]] = field(default_factory=dict)
    wheel_signs: dict[str, float] = field(default_factory=dict)
    wheel_contact_offsets: dict[str, float] = field(default_factory=dict)
    removed_joints: tuple[str, ...] = ()
    generated_joints: tuple[str, ...] = ()
    drive_limits: dict[str, float] = field(default_factory=dict)

    def drive_actuators(self, requested: Iterable[str]) -> list[Actuator]:
        """The inputs made by the requested drive joints (named, with a transmission or an effort).

        A body-ball joint gives two inputs (about y, then about x), a gimbal's revolute joint one
        about its axis; the requested wheels of an axle give one, ``sum_j s_j e_j / k`` over the ``k`` requested wheels, so that a unit
        input is a unit total torque about the axle.
        """
        requested = list(dict.fromkeys(requested))  # in the order asked for
        out: list[Actuator] = [act for joint in requested for act in self.ball_drive.get(joint, ())]
        motors = [j for j in self.wheel_signs if j in requested]
        if motors:
            out.append(Actuator(name="+".join(motors), joints={j: self.wheel_signs[j] / len(motors) for j in motors}))
        return out


def _path(description: Description, top: str, link: str):
    """Joints from link ``top`` down to ``link`` (``top`` must be an ancestor)."""
    parent = {j.child: j for j in description.joints.values()}
    out = []
    while link != top:
        joint = parent[link]
        out.append(joint)
        link = joint.parent
    return out[::-1]


class _Writer:
    """Appends generated links and joints to the tree with names not used by the file."""

    def __init__(self, tree: ET.Element):
        self.tree = tree
        self.used = {el.get("name") for el in tree if el.tag in ("link", "joint")}
        self.created: list[ET.Element] = []
        if len(tree):
            tree[-1].tail = "\n  "
        self.tree.append(ET.Comment(" the ground model: world -> contact centre -> body (shapeplan.model.ground) "))
        self.created.append(self.tree[-1])

    def finish(self) -> None:
        """Indent the generated elements like the file's own."""
        for el in self.created:
            ET.indent(el, space="  ", level=1)
            el.tail = "\n  "
        self.created[-1].tail = "\n"

    def name(self, wanted: str) -> str:
        name = wanted
        while name in self.used:
            name += "_ground"
        self.used.add(name)
        return name

    def world(self) -> str:
        """The world link (first in the file, so that it is the root)."""
        name = self.name("world")
        el = ET.Element("link", name=name)
        el.tail = "\n  "
        self.tree.insert(0, el)
        return name

    def link(self, wanted: str) -> str:
        name = self.name(wanted)
        self.created.append(ET.SubElement(self.tree, "link", name=name))
        return name

    def joint(self, wanted: str, jtype: str, parent: str, child: str, xyz, rpy, axis, limit: float) -> str:
        name = self.name(wanted)
        el = ET.SubElement(self.tree, "joint", name=name, type=jtype)
        self.created.append(el)
        ET.SubElement(el, "parent", link=parent)
        ET.SubElement(el, "child", link=child)
        ET.SubElement(el, "origin", xyz=_fmt(xyz), rpy=_fmt(rpy))
        if jtype != "fixed":
            ET.SubElement(el, "axis", xyz=_fmt(axis))
            ET.SubElement(el, "limit", lower=repr(-limit), upper=repr(limit), effort="0.0", velocity="1000.0")
        return name

    def hang(self, parent: str, child: str, T_child: np.ndarray, centre: np.ndarray) -> None:
        """Fix ``child`` (world pose ``T_child`` at the reference) under the world-aligned frame ``parent`` at ``centre``.

        A URDF joint turns about its child's frame origin: the generated joints end in massless
        frames at the centre, and the file's links hang from them by fixed joints.
        """
        xyz, rpy = _placement_xml(T_child, centre)
        self.joint(f"{child}_mount", "fixed", parent, child, xyz, rpy, (1, 0, 0), 0.0)


def _remove(tree: ET.Element, tag: str, names: Iterable[str]) -> None:
    names = set(names)
    for el in [el for el in tree if el.tag == tag and el.get("name") in names]:
        tree.remove(el)


def _placement_xml(T_child: np.ndarray, centre: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Origin (xyz, rpy) of a child at world pose ``T_child`` under a world-aligned frame at ``centre``."""
    return T_child[:3, 3] - centre, pin.rpy.matrixToRpy(T_child[:3, :3])


def reroot(description: Description, ground: GroundSpec | None = None, *,
           locked: Mapping[str, float] | None = None, free: FreeRoot | None = None) -> Rerooted:
    """Re-root a free-root URDF at its ground contact (see the module docstring).

    Args:
        description: The validated URDF (its declared tree: ``source_xml`` when present).
        ground: The sidecar's ``[ground]`` table, if any.
        locked: Locked joints ``{joint: value}`` [rad or m]: the reference pose holds them there.
        free: The free root (by default :func:`find_free_root`).

    Raises:
        ModelError: No contact can be found (the message says what to add to the sidecar), the
            contact is not coaxial wheels or one ball, or a joint between body and contact is free.
        SpecError: A ``[ground]`` entry does not fit the file.
    """
    locked = dict(locked or {})
    free = free or find_free_root(description)
    if free is None:
        raise ModelError("the root is fixed to the world; there is no ground contact to re-root at",
                         path=description.path)
    tree = _tree(description)
    if free.slides:  # the world and its prismatic joints go: the sliding link is the free root
        description = replace(description, joints={n: j for n, j in description.joints.items()
                                                   if n not in free.removed_joints})
    placements = _placements(description, free, locked)
    # past the reference pose a locked joint is a weld: a wheel behind a locked gearbox joint turns
    # with the motor joint above it
    description = _locked_as_fixed(description, locked)
    shapes = _shapes(description, tree, placements)
    if free.slides and not any(shape.link == free.link for shape in shapes):
        shapes.append(_slid_shape(description, free, ground))
    contact = _find_contact(description, shapes, placements, ground, free)
    r = float(contact.radius)
    warnings: list[str] = []
    _check_radius(description, contact, placements, warnings)
    _remove(tree, "link", free.removed_links)
    _remove(tree, "joint", free.removed_joints)
    if free.slides:
        _drop_slide_transmissions(tree, free, warnings)
    w = _Writer(tree)
    if contact.kind == "ball":
        result = _reroot_ball(description, tree, w, free, contact, placements, locked, warnings)
    else:
        result = _reroot_wheels(description, tree, w, free, contact, placements, locked, warnings)
    w.finish()
    xml, lines = _written(tree)
    _drop_comments(tree)
    rerooted = validate_tree(tree, xml, path=description.path, lines=lines)
    info = GroundContact(link=contact.links[0], kind=contact.kind, radius_m=r, source=contact.source,
                         links=contact.links, drive="planar" if contact.kind == "wheel" else None)
    result["removed_joints"] = free.removed_joints + tuple(result.get("removed_joints", ()))
    generated = tuple(el.get("name") for el in w.created if el.tag == "joint" and el.get("type") != "fixed")
    return Rerooted(description=rerooted, contact=info, warnings=tuple(warnings), generated_joints=generated,
                    **result)


def _written(tree: ET.Element) -> tuple[str, dict]:
    """The URDF text of ``tree``, and the 1-based line in it of each element (for messages)."""
    xml = '<?xml version="1.0"?>\n' + ET.tostring(tree, encoding="unicode") + "\n"
    lines: dict = {}
    line = 2  # after the declaration

    def visit(el: ET.Element) -> None:
        nonlocal line
        if isinstance(el.tag, str):  # an element, not a comment
            lines[el] = line
        line += (el.text or "").count("\n")  # attribute values carry their newlines escaped
        for child in el:
            visit(child)
        line += (el.tail or "").count("\n")

    visit(tree)
    return xml, lines


def _drop_comments(tree: ET.Element) -> None:
    """Leave ``tree`` as its text parses: comments dropped, the whitespace around each joined."""
    for parent in [el for el in tree.iter() if any(not isinstance(c.tag, str) for c in el)]:
        before = None  # the element before the comment, whose tail the comment's joins
        for child in list(parent):
            if isinstance(child.tag, str):
                before = child
                continue
            if before is None:
                parent.text = ((parent.text or "") + (child.tail or "")) or None
            else:
                before.tail = ((before.tail or "") + (child.tail or "")) or None
            parent.remove(child)


def _drop_slide_transmissions(tree: ET.Element, free: FreeRoot, warnings: list[str]) -> None:
    """Drop the sliding joints' transmissions and say that their efforts (a force at the contact's centre) go."""
    driven = list(free.driven_slides)
    for tr in [el for el in tree if el.tag == "transmission"]:
        named = {(jel.get("name") or (jel.text or "").strip()) for jel in tr.findall("joint")}
        if named & set(free.slides):
            tree.remove(tr)
            driven.extend(j for j in free.slides if j in named and j not in driven)
    if driven:
        warnings.append(f"the effort(s) of prismatic joint(s) {', '.join(repr(j) for j in driven)} (a force at the "
                        f"centre of '{free.link}', which no balancing robot has) are ignored: the rolling contact "
                        "is driven between it and the body")


def _locked_as_fixed(description: Description, locked: Mapping[str, float]) -> Description:
    """``description`` with its locked joints written as fixed (the reference pose already holds their values)."""
    if not any(name in description.joints for name in locked):
        return description
    joints = {name: replace(j, type="fixed") if name in locked else j for name, j in description.joints.items()}
    return replace(description, joints=joints)


def _free_joints(path, allowed: Iterable[str], locked) -> list:
    """The movable joints of ``path`` that are neither locked nor ``allowed``."""
    allowed = set(allowed)
    return [j for j in path if j.type != "fixed" and j.name not in locked and j.name not in allowed]


def _refuse_free_joints(description, joints: list, contact_links: Iterable[str], lock: list | None = None) -> None:
    """Every joint between the body and its contact must be locked: one error naming them all, with a ready ``--lock``.

    ``lock``: the joints to lock instead, when a wheel turns on a short-range joint (a gearbox's
    backlash) behind a continuous motor joint among ``joints``: locking that one lets the wheel
    turn on its motor.
    """
    joints = list({j.name: j for j in joints}.values())
    if not joints:
        return
    names = ", ".join(f"'{j.name}' ({j.type})" for j in joints)
    contact = ", ".join(f"'{n}'" for n in dict.fromkeys(contact_links))
    it = "it" if len(joints) == 1 else "them"
    lie = f"joint{'s' if len(joints) > 1 else ''} {names} lie{'s' if len(joints) == 1 else ''}"
    if lock:
        lock = list({j.name: j for j in lock}.values())
        held = ", ".join(f"'{j.name}'" for j in lock)
        raise ModelError(f"{lie} between the body and the ground contact {contact}: the wheel turns on {it}, behind "
                         f"the short-range joint(s) {held} (a gearbox's backlash, say); lock those "
                         f"(--lock '{','.join(j.name for j in lock)}', or [lock] in {_sidecar_name(description)}) so "
                         f"that the wheel turns on its motor joint", path=description.path,
                         element=f"joint '{joints[0].name}'", line=joints[0].line)
    pattern = ",".join(j.name for j in joints)
    raise ModelError(f"{lie} between the body and the ground contact {contact}: on the ground the robot closes a loop "
                     f"through {it}; lock {it} (--lock '{pattern}' holds {it} at 0; give a pose with "
                     f"--lock '{joints[0].name}=VALUE', or [lock] in {_sidecar_name(description)})",
                     path=description.path, element=f"joint '{joints[0].name}'", line=joints[0].line)


def _ball_joints(description, tree, free: FreeRoot, ball: str, placements, c: np.ndarray, r: float, locked):
    """The joints that turn the ball against the body, removed from ``tree``, and who hangs where after.

    A spherical joint (pybullet's way) or a gimbal of revolute joints through the centre (Gazebo's),
    below the body or carrying the body above a root ball. Returns ``(drives, body, body_pose,
    ball_side, ball_pose)``: the drive joints (empty for a root ball with nothing above it), the
    link that rides on the lean joints and its reference pose, and the link the ball's rotation
    joints carry and its pose (None: the root ball itself).
    """
    drives = []
    body, body_pose, ball_side, ball_pose = free.link, free.pose, None, None
    if ball == free.link:  # the ball is the root; a body on a spherical joint above it, if any
        cluster = _fixed_cluster(description, ball)
        above = [j for j in description.joints.values() if j.parent in cluster and j.type == "spherical"
                 and j.name not in locked]
        below = [] if above else _gimbal_above_root(description, cluster, placements, c, r)
        if free.slides and not (above or below):
            raise ModelError(f"link '{ball}' slides like a ballbot's ball ({free.why}), but no spherical joint and "
                             "no two revolute joints with orthogonal axes through its centre carry the body above "
                             "it; a ballbot's body turns about the ball's centre", path=description.path,
                             element=f"link '{ball}'")
        if above or below:
            drives = [above[0]] if above else below
            _remove(tree, "joint", [j.name for j in drives])
            body, body_pose, ball_side, ball_pose = drives[-1].child, placements[drives[-1].child], ball, free.pose
    else:
        path = _path(description, free.link, ball)
        turning = [j for j in path if j.type in ("spherical", "floating") and j.name not in locked]
        gimbal = [] if turning else _gimbal(description, ball, placements, c, r)
        if not turning and not gimbal:
            joints = ", ".join(f"'{j.name}' ({j.type}{', locked' if j.name in locked else ''})" for j in path)
            raise ModelError(f"the ball '{ball}' is not on a spherical joint below the body '{free.link}' (joints "
                             f"between them: {joints}); a ballbot's ball turns under the body on a spherical joint "
                             "(pybullet's way) or on two revolute joints with orthogonal axes through its centre "
                             "(Gazebo's)", path=description.path, element=f"link '{ball}'")
        drives = [turning[-1]] if turning else gimbal
        _refuse_free_joints(description, _free_joints(path, [j.name for j in drives], locked), [ball])
        _remove(tree, "joint", [j.name for j in drives])
        ball_side, ball_pose = drives[-1].child, placements[drives[-1].child]
    return drives, body, body_pose, ball_side, ball_pose


def _reroot_ball(description, tree, w: _Writer, free: FreeRoot, contact: _Contact, placements, locked, warnings):
    ball = contact.links[0]
    r = contact.radius
    c = contact.centre
    drives, body, body_pose, ball_side, ball_pose = _ball_joints(description, tree, free, ball, placements, c, r,
                                                                 locked)
    sph = drives[0] if drives else None
    transmitted = []  # a <transmission> on a removed ball joint: the ball drive is a motor
    for tr in [el for el in tree if el.tag == "transmission" and sph is not None]:
        named = {(jel.get("name") or (jel.text or "").strip()) for jel in tr.findall("joint")}
        for j in drives:
            if j.name in named:
                tree.remove(tr)
                transmitted.append(j.name)
                break
    world = w.world()
    gx_link = w.link("ground_x_link")
    centre = w.link(f"{ball}_center")
    gx = w.joint("ground_x", "prismatic", world, gx_link, (0, 0, r), (0, 0, 0), (1, 0, 0), _GROUND_LIMIT)
    gy = w.joint("ground_y", "prismatic", gx_link, centre, (0, 0, 0), (0, 0, 0), (0, 1, 0), _GROUND_LIMIT)
    ry_link = w.link(f"{ball}_ry_link")
    ry = w.joint(f"{ball}_ry", "revolute", centre, ry_link, (0, 0, 0), (0, 0, 0), (0, 1, 0), _BALL_LIMIT)
    rx_link = w.link(f"{ball}_rx_link")
    rx = w.joint(f"{ball}_rx", "revolute", ry_link, rx_link, (0, 0, 0), (0, 0, 0), (1, 0, 0), _BALL_LIMIT)
    # a rotation w about +y moves the centre by w y x (0, 0, r) = (w r, 0, 0); about +x by (0, -w r, 0)
    couplings = [Coupling(joint=ry, follows={gx: 1.0 / r}), Coupling(joint=rx, follows={gy: -1.0 / r})]
    for link in links_fixed_below(description.joints.values(), ball):
        inertial = description.links[link].inertial
        isotropic_ball(tree, inertial, link, placements[link], warnings)
        mass_on_axis(tree, inertial, link, placements[link], c, None, r, warnings, what="ball")
    if sph is None:  # the ball is the root (a pendulum-driven sphere): what hangs inside turns with it
        w.hang(rx_link, free.link, free.pose, c)
        warnings.append(f"ball '{ball}' is the root link: it rolls without slip and does not spin about the "
                        "vertical, carrying what hangs inside it")
        inside = [n for n in placements if n not in _fixed_cluster(description, ball)
                  and description.links[n].inertial is not None]
        mass = sum(description.links[n].inertial.mass for n in inside)
        if mass > 0.0:
            height = sum(description.links[n].inertial.mass * (placements[n][:3, :3] @ description.links[n].inertial.com
                                                                + placements[n][:3, 3])[2] for n in inside) / mass - c[2]
            if height < 0.0:
                warnings.append(f"the {mass:.3g} kg inside ball '{ball}' hangs {-height * 1e3:.3g} mm below its centre "
                                "at the reference pose: a pendulum-driven sphere, which the ball model (a body "
                                "balanced above the ball on a spherical joint) does not describe")
        return {"couplings": tuple(couplings), "output_link": centre}
    lean_y_link = w.link("lean_y_link")
    lean_y = w.joint("lean_y", "revolute", centre, lean_y_link, (0, 0, 0), (0, 0, 0), (0, 1, 0), _LEAN_LIMIT)
    lean_x_link = w.link("lean_x_link")
    lean_x = w.joint("lean_x", "revolute", lean_y_link, lean_x_link, (0, 0, 0), (0, 0, 0), (1, 0, 0), _LEAN_LIMIT)
    w.hang(lean_x_link, body, body_pose, c)
    w.hang(rx_link, ball_side, ball_pose, c)
    limits: dict[str, float] = {}
    if sph.type == "spherical" or sph.type == "floating":
        # the planar-decoupled motors of robots/ballbot: torque between ball and body about y, then x
        drive = {sph.name: (Actuator(name=f"{sph.name}_y", joints={ry: 1.0, lean_y: -1.0}),
                            Actuator(name=f"{sph.name}_x", joints={rx: 1.0, lean_x: -1.0}))}
        said = f"joint '{sph.name}' between ball and body is its drive when named in --actuated (or in a " \
               "<transmission>): one input about y, one about x"
    else:
        # a joint's torque acts + on its child: the ball below a body-rooted gimbal, the body above a root ball
        # the torque acts + on the joint's child: the ball below a body-rooted gimbal, the body above a root
        # ball; a sliding ball's joints only orient the body, so its input is the torque on the ball (robots/ballbot)
        sign = -1.0 if ball == free.link and not free.slides else 1.0
        drive = _gimbal_drive(description, tree, w, drives, placements, lean_x_link, c, (ry, rx, lean_y, lean_x),
                              warnings, sign=sign)
        if free.slides:
            transmitted = [j.name for j in drives if drive[j.name]]
        limits = {j.name: j.effort for j in drives if j.effort is not None and j.effort > 0.0 and drive[j.name]}
        said = f"its revolute joints {', '.join(repr(j.name) for j in drives)} (a gimbal) are its drive, each " \
               "a motor when it has an effort limit, a <transmission> or is named in --actuated, acting " \
               "between ball and body about its axis"
    if free.slides:
        said = (f"the file only slides it ({free.why}), so its rolling is modelled here, driven by torques on "
                f"the ball against the body about the axes of {', '.join(repr(j) for j in transmitted)}")
    warnings.append(f"ball '{ball}' rolls without slip and does not spin about the vertical; {said}")
    names = tuple(j.name for j in drives)
    return {"couplings": tuple(couplings), "output_link": centre, "drive_joints": names, "ball_drive": drive,
            "transmitted": tuple(transmitted), "removed_joints": names, "drive_limits": limits}


def _gimbal_drive(description, tree, w: _Writer, gimbal, placements, body_frame: str, c: np.ndarray, generated,
                  warnings, sign: float = 1.0) -> dict[str, tuple[Actuator, ...]]:
    """The inputs of a ball's revolute gimbal; its dummy links ride with the body.

    A torque ``tau`` about the horizontal world axis ``a`` between ball and body does the work
    ``tau a . (w_ball - w_body)``, which at the upright is ``a_y (d ry - d lean_y) + a_x (d rx - d lean_x)``
    in the generated coordinates (the planar-decoupled motors of robots/ballbot).
    """
    ry, rx, lean_y, lean_x = generated
    drive: dict[str, tuple[Actuator, ...]] = {}
    for j in gimbal:
        a = placements[j.child][:3, :3] @ np.asarray(j.axis, dtype=float)
        if abs(a[2]) > 1.0 - HORIZONTAL_TOL:
            warnings.append(f"joint '{j.name}' turns about the vertical (a spin of ball or body, which the model "
                            "does not have): it is held still")
            drive[j.name] = ()
            continue
        if abs(a[2]) > HORIZONTAL_TOL:
            raise ModelError(f"joint '{j.name}' turns the ball about {np.round(a, 6).tolist()}, neither horizontal "
                             "nor vertical; a ball's gimbal turns it about horizontal axes", path=description.path,
                             element=f"joint '{j.name}'", line=j.line)
        coefficients = {ry: sign * a[1], lean_y: -sign * a[1], rx: sign * a[0], lean_x: -sign * a[0]}
        drive[j.name] = (Actuator(name=j.name, joints={k: float(v) for k, v in coefficients.items()
                                                       if abs(v) > 1e-12}),)
    dummies = [j.child for j in gimbal[:-1]]
    for link in dummies:  # light frames at the ball centre: welded to the body
        w.hang(body_frame, link, placements[link], c)
    mass = sum(description.links[n].inertial.mass for n in dummies if description.links[n].inertial is not None)
    if dummies:
        warnings.append(f"the gimbal's link(s) {', '.join(repr(n) for n in dummies)} "
                        f"({f'{mass:.3g} kg' if mass > 0.0 else 'massless'}) between ball "
                        "and body ride with the body")
    return drive


def _drop_wheel_mimics(tree: ET.Element, description, signs: Mapping[str, float], warnings: list[str]) -> None:
    """A wheel's ``<mimic>`` of its partner says what rolling already does: dropped, saying so.

    On the ground each wheel joint follows the rolling (``theta_j = s_j (x / r - lean)``), so a
    mimic between wheels of the axle is redundant when it agrees (``multiplier = s_j / s_k``,
    no offset) and contradicts the rolling otherwise.
    """
    for name in signs:
        mimic = description.joints[name].mimic
        if mimic is None:
            continue
        who = f"joint '{name}'"
        wanted = signs[name] / signs[mimic.joint] if mimic.joint in signs else None
        if wanted is None or abs(mimic.multiplier - wanted) > 1e-9 or mimic.offset != 0.0:
            need = f" (rolling gives multiplier {wanted:g}, offset 0)" if wanted is not None else ""
            raise ModelError(f"{who} turns a wheel on the ground, so its angle follows the rolling, but its <mimic> "
                             f"makes it follow joint '{mimic.joint}' with multiplier {mimic.multiplier:g}, offset "
                             f"{mimic.offset:g}{need}; remove the <mimic>", path=description.path,
                             element=who, line=description.joints[name].line)
        el = next(e for e in tree.findall("joint") if e.get("name") == name)
        el.remove(el.find("mimic"))
        warnings.append(f"{who}: its <mimic> of wheel joint '{mimic.joint}' agrees with the rolling, which couples "
                        "both wheels already: dropped")


def _wheels_continuous(tree: ET.Element, description, wheels: Iterable[str], warnings: list[str]) -> None:
    """Write revolute wheel joints as continuous: rolling turns a wheel past any limit, saying so once.

    Exporters write wheels as ``revolute`` (with no limits, +-2 pi or +-62832 rad); on the ground
    the wheel angle follows the rolling (36 rad on a 3 m line with a 0.08 m wheel), so its limits
    say nothing about the robot. The effort and velocity limits stay.
    """
    dropped = []
    for name in wheels:
        joint = description.joints[name]
        if joint.type != "revolute":
            continue
        el = next(e for e in tree.findall("joint") if e.get("name") == name)
        el.set("type", "continuous")
        limit = el.find("limit")
        if limit is not None:
            for attr in ("lower", "upper"):
                limit.attrib.pop(attr, None)
        rng = "none" if joint.lower is None else f"[{joint.lower:g}, {joint.upper:g}] rad"
        dropped.append(f"'{name}' ({rng})")
    if dropped:
        warnings.append(f"revolute wheel joint(s) {', '.join(dropped)}: rolling turns a wheel past any limit, so "
                        "they are taken as continuous and their position limits dropped")


def _joints_on_axle(tree: ET.Element, description, contact: _Contact, placements, c: np.ndarray, a: np.ndarray,
                    warnings: list[str]) -> dict[str, np.ndarray]:
    """Move each wheel joint a CAD export put a little off the common axle onto it, saying so.

    Coaxial partners are accepted within ``PARTNER_RTOL * r`` of one axle line; a wheel turning
    about its own line that far off the modelled axle would swing its mass about it, and the
    inertia would change with the ground position. Returns the placements after the move.
    """
    moved = dict(placements)
    for link in contact.links:
        joint_name = _wheel_axis(description, link, placements, a)[1]
        if joint_name is None:
            continue
        joint = description.joints[joint_name]
        d = placements[joint.child][:3, 3] - c
        off = d - a * float(a @ d)
        size = float(np.linalg.norm(off))
        if size <= 1e-12:
            continue
        el = next(e for e in tree.findall("joint") if e.get("name") == joint_name)
        origin = el.find("origin")
        if origin is None:
            origin = ET.SubElement(el, "origin")
        origin.set("xyz", _fmt(np.asarray(joint.xyz, dtype=float) - placements[joint.parent][:3, :3].T @ off))
        origin.set("rpy", _fmt(joint.rpy))
        below = [joint.child]
        for child in below:  # the wheel and everything fixed below it move with the joint
            moved[child] = moved[child].copy()
            moved[child][:3, 3] -= off
            below.extend(j.child for j in description.joints.values() if j.parent == child)
        warnings.append(f"joint '{joint_name}' of wheel '{link}' is {size * 1e3:.3g} mm off the common axle of "
                        f"{', '.join(repr(n) for n in contact.links)} (a CAD export's offset): moved onto it")
    return moved


def _wheel_mass_on_axle(tree: ET.Element, description, contact: _Contact, placements, c: np.ndarray,
                        a: np.ndarray, r: float, warnings: list[str]) -> None:
    """Each wheel's joint axis onto the axle ``a``, its COM onto that axis and its inertia symmetric about it.

    See :mod:`shapeplan.model.cad_offsets`: what an exporter's rounding leaves would otherwise make the
    inertia change with the wheel angle, so with the ground position.
    """
    wheels = {}
    for link in contact.links:
        joint_name = _wheel_axis(description, link, placements, a)[1]
        if joint_name is not None:
            wheels[joint_name] = description.joints[joint_name]
    snap_axes(tree, wheels, placements, a, warnings)
    spinning = {j.child: placements[j.child][:3, 3] for j in wheels.values()} or {contact.links[0]: c}
    for top, point in spinning.items():
        for link in links_fixed_below(description.joints.values(), top):
            inertial = description.links[link].inertial
            mass_on_axis(tree, inertial, link, placements[link], point, a, r, warnings)
            inertia_about_axis(tree, inertial, link, placements[link], a, warnings)


def _reroot_sliding_wheel(description, tree, w: _Writer, free: FreeRoot, contact: _Contact, axle: str, gx: str,
                          a: np.ndarray, locked, warnings) -> dict:
    """A wheel the file only slides (:func:`find_sliding_contact`): it rolls, the body keeps the file's pitch joint.

    The file's joint between wheel and body pitched the body over a wheel that never turned, so
    it is the body's lean: it moves to the axle frame, the wheel turns below it on a generated
    joint rolling with the ground (``roll = x / r``), and the motor acts between wheel and body,
    ``roll - lean`` (robots/wheeled_pendulum).
    """
    r, c = contact.radius, contact.centre
    body = [j for j in description.joints.values() if j.parent in _fixed_cluster(description, free.link)
            and j.type != "fixed" and j.name not in locked]
    if len(body) != 1 or body[0].type not in ("revolute", "continuous"):
        raise ModelError(f"wheel '{free.link}' slides like a wheeled pendulum's wheel ({free.why}), but not one "
                         "revolute joint carries the body above it; a wheeled pendulum's body pitches about the "
                         "wheel's axle", path=description.path, element=f"link '{free.link}'")
    joint = body[0]
    T = np.eye(4)
    T[:3, 3] = -c
    T = T @ free.pose @ _transform(joint.xyz, joint.rpy)
    el = next(e for e in tree.findall("joint") if e.get("name") == joint.name)
    el.find("parent").set("link", axle)
    origin = el.find("origin")
    if origin is None:
        origin = ET.SubElement(el, "origin")
    origin.set("xyz", _fmt(T[:3, 3]))
    origin.set("rpy", _fmt(pin.rpy.matrixToRpy(T[:3, :3])))
    roll_link = w.link(f"{free.link}_roll_link")
    roll = w.joint(f"{free.link}_roll", "revolute", axle, roll_link, (0, 0, 0), (0, 0, 0), a, _BALL_LIMIT)
    w.hang(roll_link, free.link, free.pose, c)
    lean_axis = free.pose[:3, :3] @ _transform(joint.xyz, joint.rpy)[:3, :3] @ np.asarray(joint.axis, dtype=float)
    s = 1.0 if float(lean_axis @ a) > 0 else -1.0
    if np.linalg.norm(np.cross(lean_axis, a)) > HORIZONTAL_TOL:
        raise ModelError(f"joint '{joint.name}' pitches the body about {np.round(lean_axis, 6).tolist()}, not about the "
                         f"axle of wheel '{free.link}'", path=description.path, element=f"joint '{joint.name}'",
                         line=joint.line)
    motor = joint.name
    warnings.append(f"wheel '{free.link}' rolls without slip in the plane of its heading; the file only slides it "
                    f"({free.why}), so its rolling is modelled here, driven by the torque on the wheel against the "
                    f"body about the axle (joint '{motor}' is the body's lean); yaw is not modelled")
    return {"couplings": (Coupling(joint=roll, follows={gx: 1.0 / r}),), "output_link": axle,
            "drive_joints": (motor,), "transmitted": (motor,), "removed_joints": (),
            "ball_drive": {motor: (Actuator(name=f"{free.link}_motor", joints={roll: 1.0, motor: -s}),)}}


def _reroot_wheels(description, tree, w: _Writer, free: FreeRoot, contact: _Contact, placements, locked, warnings):
    r = contact.radius
    c = contact.centre
    a = np.array([contact.axis[0], contact.axis[1], 0.0])
    a /= np.linalg.norm(a)
    h = np.cross(a, (0.0, 0.0, 1.0))
    forward = free.pose[:3, 0] if abs(free.pose[0, 0]) > 1e-9 else free.pose[:3, 1]
    if h @ forward < 0:  # head along the body's +x
        a, h = -a, -h
    world = w.world()
    gx_link_name = w.link("axle_center")
    gx = w.joint("ground_x", "prismatic", world, gx_link_name, (0, 0, r), (0, 0, 0), h, _GROUND_LIMIT)
    placements = _joints_on_axle(tree, description, contact, placements, c, a, warnings)
    _wheel_mass_on_axle(tree, description, contact, placements, c, a, r, warnings)
    if free.slides:
        return _reroot_sliding_wheel(description, tree, w, free, contact, gx_link_name, gx, a, locked, warnings)
    if free.link in contact.links or _wheel_axis(description, contact.links[0], placements, a)[1] is None:
        # the wheel is the root (a unicycle): it rolls, x = r * angle, carrying what hangs from it
        roll_link = w.link("roll_link")
        roll = w.joint("roll", "revolute", gx_link_name, roll_link, (0, 0, 0), (0, 0, 0), a, _BALL_LIMIT)
        w.hang(roll_link, free.link, free.pose, c)
        warnings.append(f"wheel '{contact.links[0]}' is the root link: it rolls in the plane of its heading "
                        "carrying what hangs from it; yaw is not modelled")
        return {"couplings": (Coupling(joint=roll, follows={gx: 1.0 / r}),), "output_link": gx_link_name}
    lean_link = w.link("lean_link")
    lean = w.joint("lean", "revolute", gx_link_name, lean_link, (0, 0, 0), (0, 0, 0), a, _LEAN_LIMIT)
    w.hang(lean_link, free.link, free.pose, c)
    free_joints, backlash = [], []
    for link in contact.links:
        joint_name = _wheel_axis(description, link, placements, None)[1]
        path = _path(description, free.link, description.joints[joint_name].child)
        loose = _free_joints(path, [joint_name], locked)
        free_joints.extend(loose)
        if not wheel_like(description.joints[joint_name]) and any(wheel_like(j) for j in loose):
            backlash.append(description.joints[joint_name])  # the wheel's own joint cannot roll: lock it instead
    _refuse_free_joints(description, free_joints, contact.links,
                        backlash if free_joints and len(backlash) == len(contact.links) else None)
    couplings, signs = [], {}
    for link in contact.links:
        axis, joint_name = _wheel_axis(description, link, placements, None)
        if joint_name in signs:  # two collision links on one wheel joint (a hub and its tyre)
            continue
        s = 1.0 if axis @ a > 0 else -1.0
        signs[joint_name] = s
        # the wheel's angle about a is lean + s theta = x / r (rolling): theta = s (x / r - lean)
        couplings.append(Coupling(joint=joint_name, follows={gx: s / r, lean: -s}))
    _drop_wheel_mimics(tree, description, signs, warnings)
    _wheels_continuous(tree, description, signs, warnings)
    offsets = _contact_offsets(description, contact, placements, c, a, signs)
    if len(contact.links) > 1:
        warnings.append("wheels " + ", ".join(f"'{n}'" for n in contact.links) + " on one axle act as one: "
                        "the model is planar along the heading and yaw (turning) is not modelled")
    else:
        warnings.append(f"wheel '{contact.links[0]}' rolls in the plane of its heading; yaw is not modelled")
    return {"couplings": tuple(couplings), "output_link": gx_link_name, "drive_joints": tuple(signs),
            "wheel_signs": signs, "wheel_contact_offsets": offsets}


def _contact_offsets(description, contact: _Contact, placements, c: np.ndarray, a: np.ndarray,
                     signs: dict[str, float]) -> dict[str, float]:
    """Wheel joint -> where its tyre meets the floor along the axle: ``a · (centre_j - c)`` [m].

    A tyre need not be centred on its joint's origin (a hub's frame at the motor flange, the tyre
    outboard of it): turning, each wheel rolls at its contact, so that, not the joint, sets the
    track. A joint with several contact links (a hub and its tyre) takes their mean.
    """
    by_joint: dict[str, list[float]] = {}
    for link, centre in zip(contact.links, contact.centres):
        joint = _wheel_axis(description, link, placements, None)[1]
        if joint in signs:
            by_joint.setdefault(joint, []).append(float(a @ (np.asarray(centre) - c)))
    return {joint: float(np.mean(values)) for joint, values in by_joint.items()}
