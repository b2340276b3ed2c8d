"""The robot on the floor as MuJoCo simulates it: a free body on its ball or wheels, written as a URDF.

shapeplan plans on a world-rooted tree in which the ground translations, the lean and the
rolling are joints (:mod:`shapeplan.model.ground`). On a floor the robot is a free body and the
rolling is the contact's; :func:`free_body` gives the URDF of that body:

* a free-root file (``system.model_info.root == "floating"``, the published style of
  ``tests/fixtures/published``): the file itself, its declared tree as the loader read it
  (:attr:`~shapeplan.model.parsed_urdf.Description.source_xml`: ``spherical`` joints kept,
  rounded angles read as exact), its root link the free body. What the model holds differently
  is held the same way: Drake's ``world`` link and ``floating`` joint are removed (the body is
  the floating joint's child), a joint the System locks is ``fixed`` at its value, and a link
  the loader took as massless (a sensor frame with a rounded inertia) has no ``<inertial>``;
* a world-rooted model whose rolling is written as couplings (``robots/ballbot``,
  ``robots/wheeled_pendulum``): its free-body twin, written the way the published twins write
  the same robot. The body (the child of the lean joints) is the root; the ball hangs from it on
  a ``spherical`` joint at the ball's centre, a wheel on a ``continuous`` joint about its axle;
  the ground translations, leans and rolling joints and the massless frames between them are
  removed, and every other link is kept as written (a frame with a visual at the contact's
  centre, the axle rod, fixed to the body);
* a world-rooted model without couplings (a cart on its rail): ``None``; MuJoCo compiles its
  URDF as it is.

The placements of the twin's joints are the model's, at the URDF's zero configuration.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ...errors import ModelError
from ...model.description import parse_urdf, read_description
from ...model.free_root import find_free_root
from ...model.parsed_urdf import Description, Joint
from ...model.system import System

__all__ = ["FreeBody", "free_body"]

#: Largest relative difference between the rolling radius of a model's coupling and its collision shape.
RADIUS_RTOL = 1e-6


@dataclass(frozen=True)
class FreeBody:
    """A robot as a free body standing on the floor on its contact.

    Attributes:
        urdf: URDF text whose root link is the free body.
        root: Name of the root link (also a frame of ``system.model``, so its pose is comparable).
        contacts: Links that touch the floor (one ball; one wheel, or the wheels of one axle).
        kind: ``"ball"`` or ``"wheel"``.
        radius_m: Rolling radius [m].
        source: ``"the file"`` or ``"the twin of the world-rooted model"``.
    """

    urdf: str
    root: str
    contacts: tuple[str, ...]
    kind: str
    radius_m: float
    source: str


def free_body(system: System) -> FreeBody | None:
    """The free-body URDF of ``system``'s robot (module docstring), or None for a robot on a rail.

    Raises:
        ModelError: The robot stands on the ground but is not a free body on one ball or one
            axle MuJoCo can simulate (locked joints, a free-root model read from text, a
            coupling that rolls at another radius than the contact's collision shape); the
            message names the link or joint.
    """
    info = system.model_info
    if info.root == "floating":
        return _published(system)
    if info.locked:
        raise ModelError(f"engine='mujoco' simulates this world-rooted model's joints as they are; joints "
                         f"{', '.join(sorted(info.locked))} are locked: load {system.name} without lock",
                         path=system.path)
    couplings = [name for name in system.model.names[1:] if name not in _independent_joints(system)]
    if not couplings:
        return None
    return _twin(system, parse_urdf(system.urdf_xml, path=system.path))


def _held(system: System, description: Description) -> dict[str, np.ndarray]:
    """Each file joint the System locks -> its child link's placement (4, 4) in its parent link's frame.

    The placement is the model's own (the locked value through the joint, whatever its type: a
    revolute angle, a prismatic travel, a spherical joint's three angles). A spherical joint
    locked by one or two of its axes moves in MuJoCo as a whole: refused.

    Raises:
        ModelError: A spherical joint is only partly locked.
    """
    locked = system.model_info.locked
    model = system.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, system.configuration(np.zeros(system.n)))
    held = {}
    for name, joint in description.joints.items():
        axes = [f"{name}_{a}" for a in "xyz"]
        if name not in locked and not any(k in locked for k in axes):
            continue
        if name not in locked and not all(k in locked for k in axes):
            raise ModelError(f"engine='mujoco' holds a locked joint fixed; spherical joint '{name}' is locked by "
                             f"{', '.join(k for k in axes if k in locked)} only, and would turn freely in MuJoCo: "
                             f"lock it whole (--lock {name}=VALUE) or not at all", path=system.path)
        parent, child = (data.oMf[model.getFrameId(link, pin.FrameType.BODY)] for link in (joint.parent, joint.child))
        held[name] = (parent.actInv(child)).homogeneous
    return held


def _hold(element: ET.Element, placement: np.ndarray, tag) -> None:
    """Make the ``<joint>`` ``element`` a fixed joint at ``placement`` (4, 4): its child in its parent's frame."""
    for child in [c for c in element if tag(c) in ("origin", "axis", "limit", "dynamics", "mimic",
                                                   "safety_controller", "calibration")]:
        element.remove(child)
    ET.SubElement(element, "origin", xyz=" ".join(repr(float(v)) for v in placement[:3, 3]),
                  rpy=" ".join(repr(float(v)) for v in pin.rpy.matrixToRpy(placement[:3, :3])))
    element.set("type", "fixed")


def _independent_joints(system: System) -> set[str]:
    return {name.split("[")[0] for name in system.coordinates.independent}


def _published(system: System) -> FreeBody:
    """The free-root file itself, its root the free body."""
    ground = system.model_info.ground
    if system.path is None or ground is None:
        raise ModelError(f"{system.name} was re-rooted from text: engine='mujoco' compiles the file itself; "
                         "load it from its path")
    description = read_description(system.path)
    if description.root in ground.links:
        raise ModelError(f"the root link '{description.root}' is the contact itself (nothing leans above it): "
                         "engine='mujoco' needs a body standing on a ball or wheels", path=system.path)
    free = find_free_root(description)
    body = free.link if free is not None else description.root
    return FreeBody(urdf=_free_body_text(description, free, _held(system, description)), root=body,
                    contacts=tuple(ground.links or (ground.link,)), kind=ground.kind, radius_m=float(ground.radius_m),
                    source="the file")


def _free_body_text(description: Description, free, held: dict[str, np.ndarray]) -> str:
    """The file's text with its free body as the root, its locked joints held, its massless links massless.

    * Drake's style roots a ``world`` link and joins the body to it by a ``floating`` joint: both
      are removed (the scene gives the body its own free joint);
    * a joint the System locks (a wheel-legged robot's hips and knees) is ``fixed`` where the
      model holds it (``held``: the child's placement in its parent's frame, :func:`_held`);
    * a sensor frame of 1e-5 kg whose inertia is not positive semi-definite (an exporter's
      rounding) is massless in the model, and MuJoCo refuses such an inertia: its ``<inertial>``
      is removed.
    """
    root = ET.fromstring(description.source_xml)

    def tag(element) -> str:
        return element.tag if isinstance(element.tag, str) else ""

    edited = False
    for element in root.iter():  # a default XML namespace (Drake's) means nothing to a URDF reader
        if isinstance(element.tag, str) and element.tag.startswith("{"):
            element.tag = element.tag.split("}", 1)[1]
            edited = True
    root.attrib.pop("xmlns", None)
    if free is not None and free.removed_joints:
        for element in list(root):
            if (tag(element) == "link" and element.get("name") in free.removed_links) or \
                    (tag(element) == "joint" and element.get("name") in free.removed_joints):
                root.remove(element)
                edited = True
    for element in (element for element in root if tag(element) == "joint" and element.get("name") in held):
        _hold(element, held[element.get("name")], tag)
        edited = True
    for link in (element for element in root if tag(element) == "link"):
        inertial = next((child for child in link if tag(child) == "inertial"), None)
        known = description.links.get(link.get("name"))
        if inertial is not None and known is not None and known.inertial is None:
            link.remove(inertial)
            edited = True
    if not edited:
        return description.source_xml
    return '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


@dataclass(frozen=True)
class _Chains:
    """The generated joints of a world-rooted rolling model: world to centre, centre to body, centre to contact."""

    ground: list[Joint]  # from the centre up to the world
    lean: list[Joint]
    roll: list[Joint]
    body: str
    contact: str
    kind: str


def _twin(system: System, description: Description) -> FreeBody:
    """The free-body twin of a world-rooted model whose rolling is written as couplings."""
    chains = _chains(system, description)
    radius = _collision_radius(chains.contact, chains.kind, system)
    _check_rolling_radius(system, chains.contact, radius)
    return FreeBody(urdf=_twin_text(system, description, chains), root=chains.body, contacts=(chains.contact,),
                    kind=chains.kind, radius_m=radius, source="the twin of the world-rooted model")


def _chains(system: System, description: Description) -> _Chains:
    """The ground translations above the output link (the contact's centre); the lean and rolling chains below it."""
    independent = _independent_joints(system)
    shape, external = set(system.coordinates.shape_names), set(system.coordinates.external_names)
    centre = system.output_link
    children: dict[str, list[Joint]] = {}
    for joint in description.joints.values():
        children.setdefault(joint.parent, []).append(joint)
    parent = {j.child: j for j in description.joints.values()}
    ground, link = [], centre
    while link in parent:
        ground.append(parent[link])
        link = parent[link].parent
    bad = [j.name for j in ground if j.type != "prismatic" or j.name not in external]
    if bad:
        raise ModelError(f"output link '{centre}' is not reached from the world by ground translations alone "
                         f"(joint {', '.join(repr(b) for b in bad)}): engine='mujoco' cannot stand it on the floor",
                         path=system.path)

    def chain(joint: Joint, belongs) -> list[Joint]:
        """Joints from ``joint`` down through massless single-child frames while ``belongs``."""
        joints = [joint]
        while True:
            below = children.get(joints[-1].child, [])
            if (description.links[joints[-1].child].inertial is None and len(below) == 1 and below[0].movable
                    and belongs(below[0])):
                joints.append(below[0])
            else:
                return joints

    leans = [chain(j, lambda j: j.name in shape) for j in children.get(centre, []) if j.name in shape]
    rolls = [chain(j, lambda j: j.name not in independent) for j in children.get(centre, [])
             if j.movable and j.name not in independent]
    if len(leans) != 1 or len(rolls) != 1:
        raise ModelError(f"engine='mujoco' stands a body leaning on one ball or wheel: link '{centre}' has "
                         f"{len(leans)} lean chain(s) and {len(rolls)} rolling chain(s) below it", path=system.path)
    lean, roll = leans[0], rolls[0]
    kind = {1: "wheel", 2: "ball"}.get(len(roll))
    if kind is None or any(j.type not in ("revolute", "continuous") for j in roll):
        raise ModelError(f"link '{roll[-1].child}' rolls on {len(roll)} joints ({', '.join(j.name for j in roll)}): "
                         "engine='mujoco' takes a ball on two revolute joints or a wheel on one", path=system.path)
    massive = [j.child for j in ground + lean[:-1] + roll[:-1] if description.links[j.child].inertial is not None]
    if massive:
        raise ModelError(f"link '{massive[0]}' has mass but sits between the world and the body or the contact: "
                         "engine='mujoco' cannot make it part of a free body", path=system.path)
    return _Chains(ground=ground, lean=lean, roll=roll, body=lean[-1].child, contact=roll[-1].child, kind=kind)


def _twin_text(system: System, description: Description, chains: _Chains) -> str:
    """The URDF without the generated joints and frames, the contact (and what hangs at the centre) on the body."""
    model = system.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))  # the file's zero configuration
    placement = {name: data.oMf[model.getFrameId(name, pin.FrameType.BODY)].copy() for name in description.links
                 if model.existFrame(name, pin.FrameType.BODY)}
    centre, body, contact = system.output_link, chains.body, chains.contact
    tree = ET.fromstring(system.urdf_xml)
    removed = {j.name for j in chains.ground + chains.lean + chains.roll}
    kept = [j for j in description.joints.values() if j.parent == centre and j.name not in removed]
    removed |= {j.name for j in kept}
    frames = {j.child for j in chains.ground[1:] + chains.lean[:-1] + chains.roll[:-1]} | {description.root}
    attach = [(j.child, "fixed") for j in kept] + [(contact, "spherical" if chains.kind == "ball" else "continuous")]
    element = tree.find(f"link[@name='{centre}']")
    if element is not None and (element.find("visual") is not None or element.find("collision") is not None):
        attach.append((centre, "fixed"))  # a visual at the contact's centre (the axle rod) moves with the body
    else:
        frames.add(centre)
    for element in list(tree):
        if element.tag == "joint" and element.get("name") in removed:
            tree.remove(element)
        elif element.tag == "link" and element.get("name") in frames:
            tree.remove(element)
        elif element.tag == "transmission" and any(j.get("name") in removed for j in element.iter("joint")):
            tree.remove(element)
    taken = set(description.joints) - removed
    for child, joint_type in attach:
        name = {"fixed": f"{child}_on_{body}", "spherical": f"{contact}_joint",
                "continuous": chains.roll[0].name}[joint_type]
        while name in taken:
            name += "_free"
        taken.add(name)
        X = placement[body].actInv(placement[child])
        joint = ET.SubElement(tree, "joint", name=name, type=joint_type)
        ET.SubElement(joint, "parent", link=body)
        ET.SubElement(joint, "child", link=child)
        ET.SubElement(joint, "origin", xyz=_fmt(X.translation), rpy=_fmt(pin.rpy.matrixToRpy(X.rotation)))
        if joint_type == "continuous":
            ET.SubElement(joint, "axis", xyz=_fmt(chains.roll[0].axis))
    ET.indent(tree, space="  ")
    return '<?xml version="1.0"?>\n' + ET.tostring(tree, encoding="unicode") + "\n"


def _collision_radius(contact: str, kind: str, system: System) -> float:
    """Radius [m] of the contact's collision spheres (ball) or cylinders (wheel); one value."""
    element = ET.fromstring(system.urdf_xml).find(f"link[@name='{contact}']")
    shape = "sphere" if kind == "ball" else "cylinder"
    radii = {float(g.get("radius", "nan")) for c in element.findall("collision") for g in c.iter(shape)}
    if len(radii) != 1:
        raise ModelError(f"link '{contact}' rolls as a {kind}: MuJoCo's contact needs one collision {shape} radius, "
                         f"the file gives {sorted(radii) or 'none'}", path=system.path, element=f"link '{contact}'")
    return radii.pop()


def _check_rolling_radius(system: System, contact: str, radius: float) -> None:
    """The model's coupling rolls the contact at ``radius`` [m]: its centre's velocity is ω × (r e_z)."""
    model = system.model
    data = model.createData()
    q = system.configuration(np.zeros(system.n))
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    world = pin.LOCAL_WORLD_ALIGNED
    v = pin.getFrameJacobian(model, data, system.output_frame, world)[:3] @ system.P
    w = pin.getFrameJacobian(model, data, model.getFrameId(contact, pin.FrameType.BODY), world)[3:] @ system.P
    rolled = radius * np.cross(w.T, [0.0, 0.0, 1.0]).T
    scale = max(float(np.abs(v[:2]).max()), 1e-12)
    if float(np.abs(v[:2] - rolled[:2]).max()) > RADIUS_RTOL * scale:
        implied = float(np.abs(v[:2]).max() / max(np.abs(np.cross(w.T, [0.0, 0.0, 1.0]).T[:2]).max(), 1e-300))
        raise ModelError(f"link '{contact}' rolls at radius {implied:.6g} m in the model's couplings but its collision "
                         f"shape has radius {radius:.6g} m: MuJoCo's contact would roll it differently",
                         path=system.path, element=f"link '{contact}'")


def _fmt(values) -> str:
    return " ".join(repr(float(0.0 if abs(v) < 1e-15 else v)) for v in values) if len(values) else ""

