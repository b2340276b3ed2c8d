"""The MuJoCo model of a System's robot: its URDF compiled by MuJoCo, a floor, the contact and the motors.

:func:`build_scene` compiles the URDF of :func:`~.free_body.free_body` (a free body, given a
``<freejoint/>``, standing on a floor plane at ``z = 0``) or, for a cart on its rail, the
System's own URDF (its prismatic joint to the world kept, contacts off). MuJoCo reads the URDF
with ``<compiler discardvisual="false" fusestatic="false" inertiafromgeom="false"/>``, so every
link keeps the file's mass, centre of mass and inertia (a massless link on a moving joint,
a two-axis stage's intermediate frame, weighs :data:`MASSLESS_BOUND`, the least MuJoCo takes).

The inputs act between the bodies the System's inputs act between, found from the model's
Jacobians (an input's generalized force ``F[:, k] = Pᵀ Σ_j (J_ω(contact_j) − J_ω(body))ᵀ a_jk``
is a torque ``a_jk`` on contact ``j`` against the body):

* a ball drive: a torque between ball and body about axes fixed in the body (a ``general``
  actuator on a site of the ball with a reference site on the body), not a motor on the ball
  joint, whose frame spins with the ball;
* a wheel: its joint's motor (the gear is the share of the input a wheel takes, ±1/k over
  the k wheels of an axle, as the model sums them);
* a cart: the rail joint's force, from the inputs' generalized forces on the joints.

MuJoCo integrates a free body on the floor with its default semi-implicit Euler (first order:
about 0.1 mm of tracking error per millisecond of step on the ballbot's circle), a rail, which
has no contact, with RK4 (which then matches the Pinocchio plant to the micrometre). Only the
ball or wheels touch the floor (the robot's other collision shapes do not collide with each
other, and meet the floor only in a fall); one whose collision is a mesh that cannot be opened
(a ``package://`` path without its package) rolls on the model's sphere or cylinder instead,
with a :class:`ContactShapeWarning`. The contact is MuJoCo's soft contact with
rolling and torsional friction (``condim="6"``), elliptic friction cones and ``impratio``:
:class:`FloorContact` holds its parameters and their defaults.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from ...errors import InputError, ModelError
from ...model.system import System
from ...validation import positive_number
from . import require_mujoco
from .free_body import FreeBody, free_body

__all__ = ["ContactShapeWarning", "FloorContact", "Scene", "build_scene", "floor_contact", "MASSLESS_BOUND",
           "ROLLING_FRICTION_M"]

#: Mass [kg] and principal inertias [kg m^2] of a massless link on a moving joint (MuJoCo refuses zero).
MASSLESS_BOUND = 1e-13
#: Default rolling-friction coefficient of the contact [m]: the rolling-resistance torque per newton of normal load.
ROLLING_FRICTION_M = 1e-4
#: An input's torque axes must reproduce its generalized force to this relative residual.
_AXIS_RTOL = 1e-9
#: Names of what the scene adds (prefixed so that they never meet a file's names).
_PREFIX = "shapeplan_"


@dataclass(frozen=True)
class FloorContact:
    """The contact between the ball or wheels and the floor, in MuJoCo's terms.

    Attributes:
        sliding: Sliding friction coefficient [-] (rubber on a hard floor).
        torsional: Torsional friction coefficient [m]: the spin-resisting torque per newton of normal load.
        rolling: Rolling friction coefficient [m] (:data:`ROLLING_FRICTION_M`): the rolling-resisting
            torque per newton of normal load. 0 rolls without resistance, as the model does.
        timeconst: ``solref`` time constant of the contact [s]: its softness (at 4 ms the bundled
            ballbot's ball sinks about 0.04 mm into the floor, the two-wheeler's wheels 0.02 mm).
        dampratio: ``solref`` damping ratio [-].
        impratio: Ratio of frictional to normal constraint impedance [-]; above 1 it holds the
            contact from slipping more firmly (MuJoCo's recommendation with elliptic cones).
    """

    sliding: float = 1.0
    torsional: float = 0.005
    rolling: float = ROLLING_FRICTION_M
    timeconst: float = 0.004
    dampratio: float = 1.0
    impratio: float = 10.0


@dataclass(frozen=True, eq=False)
class Scene:
    """A compiled MuJoCo model of a System's robot and where the loop finds its parts.

    Attributes:
        model: The ``mujoco.MjModel``.
        xml: Its MJCF text (``MjSpec.to_xml``), to read or open in MuJoCo's viewer.
        kind: ``"ball"`` or ``"wheel"`` (a free body on the floor), or ``"rail"``.
        body: Free body (the System's leaning body) as a MuJoCo body id; -1 on a rail.
        body_frame: Name of that body's link, a frame of ``system.model``; ``""`` on a rail.
        centre_site: Site id at the contact's centre on the body (the tracked output point); -1 on a rail.
        contact_bodies: Body ids of the ball or wheels, (k,).
        contact_geoms: Geom ids of their collision shapes, the ones touching the floor, (g,).
        radius_m: Rolling radius [m]; nan on a rail.
        actuator_input: The System input each MuJoCo actuator applies, (nu,); its gear holds the share.
        joint_velocity_index: On a rail, for each velocity index of ``system.model``, MuJoCo's
            ``qvel`` index of the same joint, (nv,); empty for a free body.
        contact: The contact's parameters.
        free_body: The free body compiled (:func:`~.free_body.free_body`), None on a rail.
    """

    model: object
    xml: str
    kind: str
    body: int
    body_frame: str
    centre_site: int
    contact_bodies: tuple[int, ...]
    contact_geoms: tuple[int, ...]
    radius_m: float
    actuator_input: np.ndarray
    joint_velocity_index: np.ndarray
    contact: FloorContact = field(default_factory=FloorContact)
    free_body: FreeBody | None = None


def build_scene(system: System, *, timestep: float = 0.001, contact: FloorContact | None = None) -> Scene:
    """Compile ``system``'s robot for MuJoCo (module docstring).

    Args:
        system: The System (its URDF, inputs and output).
        timestep: MuJoCo's integration step [s].
        contact: The ball's or wheels' contact with the floor; default :class:`FloorContact`.

    Raises:
        InputError: ``mujoco`` is not installed (the message says ``pip install 'shapeplan[mujoco]'``).
        ModelError: MuJoCo cannot compile the file, or the robot is not one this plant simulates
            (:func:`~.free_body.free_body`); the message names the link, joint or input.
    """
    mujoco = require_mujoco()
    timestep = positive_number(timestep, "timestep", "[s]")
    body = free_body(system)
    spec = _compile_spec(mujoco, system.urdf_xml if body is None else body.urdf, system)
    spec.option.timestep = timestep
    spec.option.gravity = np.asarray(system.model.gravity.linear, float)
    spec.compiler.boundmass = spec.compiler.boundinertia = MASSLESS_BOUND
    if body is None:
        return _rail_scene(mujoco, spec, system)
    return _floor_scene(mujoco, spec, system, body, FloorContact() if contact is None else contact)


def _rail_scene(mujoco, spec, system: System) -> Scene:
    """The file as it is, a motor on each joint an input pushes, no contact, RK4."""
    inputs = _rail_motors(mujoco, spec, system)
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_RK4  # nothing to integrate through
    model = _compile(spec, system)
    index = np.array([model.jnt_dofadr[model.joint(name).id] for name in _rail_joints(mujoco, system, model)], int)
    return Scene(model=model, xml=spec.to_xml(), kind="rail", body=-1, body_frame="", centre_site=-1,
                 contact_bodies=(), contact_geoms=(), radius_m=math.nan, actuator_input=np.array(inputs, int),
                 joint_velocity_index=index)


def _floor_scene(mujoco, spec, system: System, body: FreeBody, contact: FloorContact) -> Scene:
    """The free body on the floor, its contact and its drives."""
    if contact.rolling >= body.radius_m:  # a resistance arm past the contact's radius: no rolling at all
        raise InputError(f"rolling_friction {contact.rolling:g} m must be less than the radius {body.radius_m:g} m of "
                         f"{', '.join(body.contacts)} (1e-4 m is a hard floor's)", option="rolling_friction")
    placements = _Placements(system, body)
    _shapes_for_meshes(mujoco, spec, body, placements, system.path)
    _stand_on_floor(mujoco, spec, body, contact)
    spec.body(body.root).add_site(name=f"{_PREFIX}centre", pos=placements.in_body(system.output_frame))
    inputs = []
    for k, link, axis in _drive_axes(system, body, placements):
        _add_drive(mujoco, spec, system, body, link, axis, f"{_PREFIX}{system.coordinates.actuators[k]}_{link}",
                   placements.in_body(placements.frame[link]))
        inputs.append(k)
    model = _compile(spec, system)
    contacts = tuple(model.body(link).id for link in body.contacts)
    geoms = tuple(g for g in range(model.ngeom)
                  if model.geom_bodyid[g] in contacts and model.geom_contype[g] + model.geom_conaffinity[g] > 0)
    return Scene(model=model, xml=spec.to_xml(), kind=body.kind, body=model.body(body.root).id, body_frame=body.root,
                 centre_site=model.site(f"{_PREFIX}centre").id, contact_bodies=contacts, contact_geoms=geoms,
                 radius_m=body.radius_m, actuator_input=np.array(inputs, int), joint_velocity_index=np.array([], int),
                 contact=contact, free_body=body)


def _compile_spec(mujoco, urdf: str, system: System):
    """The URDF as an ``MjSpec``, read with the compiler options of the module docstring."""
    root = ET.fromstring(urdf)
    for element in root.iter():  # a default XML namespace (Drake's) means nothing to MuJoCo's URDF reader
        if isinstance(element.tag, str) and element.tag.startswith("{"):
            element.tag = element.tag.split("}", 1)[1]
    root.attrib.pop("xmlns", None)
    _physics_geometry_only(root, system)
    extension = root.find("mujoco")
    if extension is None:
        extension = ET.Element("mujoco")
        root.insert(0, extension)
    compiler = extension.find("compiler")
    if compiler is None:
        compiler = ET.SubElement(extension, "compiler")
    compiler.attrib.update(discardvisual="false", fusestatic="false", inertiafromgeom="false")
    try:
        return mujoco.MjSpec.from_string(ET.tostring(root, encoding="unicode"))
    except ValueError as exc:
        raise ModelError(f"MuJoCo cannot read the URDF: {exc}", path=system.path) from None


def _physics_geometry_only(root: ET.Element, system: System) -> None:
    """Drop what MuJoCo's physics does not use and cannot always open: every ``<visual>``, and the
    ``<collision>`` meshes whose files are not found (the inertias are the URDF's, and the ball or
    wheels touch the floor through the shapes :func:`~.free_body.free_body` names). A mesh path is
    the URDF's folder's, or a ``package://NAME/...`` path under a parent folder named NAME."""
    for link in root.iter("link"):
        for visual in link.findall("visual"):
            link.remove(visual)
        for collision in link.findall("collision"):
            mesh = collision.find("geometry/mesh")
            if mesh is None:
                continue
            found = _mesh_file(mesh.get("filename", ""), system)
            if found is None:
                link.remove(collision)
            else:
                mesh.set("filename", str(found))


def _mesh_file(filename: str, system: System) -> Path | None:
    """The file a URDF's mesh ``filename`` names, or None when it is not found."""
    if system.path is None or not filename:
        return None
    base = Path(system.path).resolve().parent
    if filename.startswith("package://"):
        package, _, rest = filename[len("package://"):].partition("/")
        candidates = [parent / rest for parent in (base, *base.parents) if parent.name == package]
    elif filename.startswith("file://"):
        candidates = [Path(filename[len("file://"):])]
    else:
        candidates = [base / filename]
    return next((c for c in candidates if c.is_file()), None)


def _compile(spec, system: System):
    try:
        return spec.compile()
    except ValueError as exc:
        raise ModelError(f"MuJoCo cannot compile the URDF: {exc}", path=system.path) from None


def _rail_joints(mujoco, system: System, model) -> list[str]:
    """The System's Pinocchio joints in velocity order; each must be a 1-DoF MuJoCo joint of the same name."""
    names = []
    for joint_id in range(1, system.model.njoints):
        joint, name = system.model.joints[joint_id], system.model.names[joint_id]
        try:
            found = model.joint(name)
        except KeyError:
            found = None
        one_axis = {int(mujoco.mjtJoint.mjJNT_SLIDE), int(mujoco.mjtJoint.mjJNT_HINGE)}
        if joint.nv != 1 or found is None or int(model.jnt_type[found.id]) not in one_axis:
            raise ModelError(f"joint '{name}' of the model is not a one-axis joint of MuJoCo's compile of the file: "
                             "engine='mujoco' simulates a rail robot joint for joint", path=system.path)
        names.append(name)
    return names


def _rail_motors(mujoco, spec, system: System) -> list[int]:
    """A motor on each joint an input pushes: the inputs' generalized forces on the independent coordinates."""
    independent = system.coordinates.independent
    if len(independent) != system.model.nv:
        raise ModelError(f"{system.name} couples joints without rolling on the floor: engine='mujoco' simulates a rail "
                         "robot whose every joint is a coordinate", path=system.path)
    forces = system.coordinates.T.T @ system.F  # (n_r, m)
    inputs = []
    for k, name in enumerate(system.coordinates.actuators):
        for i in np.flatnonzero(np.abs(forces[:, k]) > 1e-12 * np.abs(forces[:, k]).max(initial=0.0)):
            spec.add_actuator(name=f"{_PREFIX}{name}_{independent[i]}", target=independent[i],
                              trntype=mujoco.mjtTrn.mjTRN_JOINT, gear=[float(forces[i, k]), 0, 0, 0, 0, 0])
            inputs.append(k)
    return inputs


def _shapes_for_meshes(mujoco, spec, body: FreeBody, placements: "_Placements", path=None) -> None:
    """A ball or wheel whose collision is a mesh MuJoCo cannot open gets the model's shape in its place.

    The model rolls it at the radius the sidecar gives (``[ground] radius``), about the centre
    at its link's frame: MuJoCo rolls a sphere of that radius there, or a cylinder about the
    wheel's axle (its spin axis relative to the body), as wide as a tenth of its diameter.
    Says so in a :class:`ContactShapeWarning`.
    """
    import warnings

    added = []
    for link in body.contacts:
        target = spec.body(link)
        if any(g.contype or g.conaffinity for g in target.geoms):
            continue
        if body.kind == "ball":
            target.add_geom(name=f"{_PREFIX}{link}_sphere", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                            size=[body.radius_m, 0, 0])
            added.append(f"a sphere of radius {body.radius_m:g} m on '{link}'")
            continue
        frame = placements.frame[link]
        spin = placements.turning(frame) - placements.turning(placements.frame[body.root])
        directions, sizes, _ = np.linalg.svd(spin)
        if sizes[0] <= 1e-9:
            raise ModelError(f"wheel '{link}' has no collision shape MuJoCo can open and does not turn against the "
                             f"body '{body.root}', so no axle for a cylinder in its place: give it a collision "
                             "cylinder", path=path)
        axle = directions[:, 0]  # the wheel's rotation against the body: about its axle (world)
        local = placements.data.oMf[frame].rotation.T @ axle
        quat = np.zeros(4)
        mujoco.mju_quatZ2Vec(quat, local)
        target.add_geom(name=f"{_PREFIX}{link}_cylinder", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                        size=[body.radius_m, 0.1 * body.radius_m, 0], quat=quat)
        added.append(f"a cylinder of radius {body.radius_m:g} m on '{link}'")
    if added:
        warnings.warn(f"MuJoCo has no collision shape it can open for {', '.join(body.contacts)} (meshes not "
                      f"found): it rolls {', '.join(added)}, the model's, in their place", ContactShapeWarning,
                      stacklevel=3)


class ContactShapeWarning(UserWarning):
    """MuJoCo rolls the model's sphere or cylinder where the file's contact mesh cannot be opened."""


def _stand_on_floor(mujoco, spec, body: FreeBody, contact: FloorContact) -> None:
    """A free joint on the body, the floor plane, and the contact's parameters on the ball's or wheels' shapes."""
    spec.body(body.root).add_freejoint(name=f"{_PREFIX}free")
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = contact.impratio
    floor = spec.worldbody.add_geom(name=f"{_PREFIX}floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 1])
    floor.contype, floor.conaffinity, floor.condim = 1, 0, 6
    floor.friction, floor.solref = _friction(contact), [contact.timeconst, contact.dampratio]
    contacts = set(body.contacts)
    for geom in spec.geoms:  # the robot's collision shapes meet the floor, never each other
        if geom.name != floor.name and (geom.contype or geom.conaffinity):
            geom.contype, geom.conaffinity = 0, 1
            if geom.parent.name in contacts:
                geom.condim, geom.priority = 6, 1
                geom.friction = _friction(contact)
                geom.solref = [contact.timeconst, contact.dampratio]


class _Placements:
    """The System's model upright (at its origin ``q = 0``): frames, Jacobians, positions in the body's frame."""

    def __init__(self, system: System, body: FreeBody):
        model = system.model
        self.model, self.data, self.P = model, model.createData(), system.P
        pin.computeJointJacobians(model, self.data, system.configuration(np.zeros(system.n)))
        pin.updateFramePlacements(model, self.data)
        self.frame = {name: model.getFrameId(name, pin.FrameType.BODY) for name in (body.root, *body.contacts)}
        self.body = self.data.oMf[self.frame[body.root]].copy()

    def in_body(self, frame: int) -> np.ndarray:
        """Position (3,) [m] of ``frame``'s origin in the body's frame."""
        return self.body.actInv(self.data.oMf[frame].translation)

    def turning(self, frame: int) -> np.ndarray:
        """Angular velocity (world axes) of ``frame`` per ``q̇``, (3, n)."""
        return pin.getFrameJacobian(self.model, self.data, frame, pin.LOCAL_WORLD_ALIGNED)[3:] @ self.P


def _drive_axes(system: System, body: FreeBody, placements: _Placements) -> list[tuple[int, str, np.ndarray]]:
    """``(input, contact link, torque axis per unit input in the body's frame)`` of every drive (module docstring)."""
    relative = [placements.turning(placements.frame[link]) - placements.turning(placements.frame[body.root])
                for link in body.contacts]
    G = np.hstack([J.T for J in relative])  # (n, 3k): generalized force of torques on the contacts against the body
    drives = []
    for k, name in enumerate(system.coordinates.actuators):
        force = system.F[:, k]
        axes = np.linalg.pinv(G) @ force  # the least-norm split over the contacts (equal on coaxial wheels)
        residual = float(np.abs(G @ axes - force).max())
        if residual > _AXIS_RTOL * max(1.0, float(np.abs(force).max())):
            raise ModelError(f"input '{name}' is not a torque between '{body.root}' and its contact "
                             f"{', '.join(body.contacts)} (residual {residual:.3g}): engine='mujoco' drives a ball or "
                             "wheels from the body", path=system.path)
        for j, link in enumerate(body.contacts):
            axis = placements.body.rotation.T @ axes[3 * j : 3 * j + 3]
            if np.abs(axis).max() > 1e-12:
                drives.append((k, link, axis))
    return drives


def _add_drive(mujoco, spec, system: System, body: FreeBody, link: str, axis: np.ndarray, name: str,
               link_position: np.ndarray) -> None:
    """A torque ``axis`` (body frame) per unit input on ``link`` against the body: its joint's motor or a site pair.

    ``link_position`` (3,) [m] is the contact's centre in the body's frame, where the reference site goes.
    """
    child = spec.body(link)
    joint = child.first_joint()
    if joint is not None and joint.type == mujoco.mjtJoint.mjJNT_HINGE:
        hinge = np.asarray(joint.axis, float)
        frame = child
        while frame is not None and frame.name != body.root:  # up to the body: through a locked leg's links
            hinge = _rotation(frame.quat) @ hinge
            frame = frame.parent
        hinge /= np.linalg.norm(hinge)
        if np.linalg.norm(np.cross(hinge, axis)) > 1e-9 * np.linalg.norm(axis):
            raise ModelError(f"the input on wheel '{link}' turns about {np.round(axis, 6).tolist()} in the body's "
                             f"frame, not about its joint's axis {np.round(hinge, 6).tolist()}", path=system.path)
        spec.add_actuator(name=name, target=joint.name, trntype=mujoco.mjtTrn.mjTRN_JOINT,
                          gear=[float(hinge @ axis), 0, 0, 0, 0, 0])
        return
    child.add_site(name=f"{name}_on_{link}")
    spec.body(body.root).add_site(name=f"{name}_on_{body.root}", pos=link_position)
    spec.add_actuator(name=name, target=f"{name}_on_{link}", refsite=f"{name}_on_{body.root}",
                      trntype=mujoco.mjtTrn.mjTRN_SITE, gear=[0, 0, 0, *map(float, axis)])


def _friction(contact: FloorContact) -> list[float]:
    return [contact.sliding, contact.torsional, contact.rolling]


def _rotation(quat) -> np.ndarray:
    w, x, y, z = (float(c) for c in quat)
    return pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()


def floor_contact(rolling_friction: float | None = None) -> FloorContact:
    """The default :class:`FloorContact`, its rolling-friction coefficient ``rolling_friction`` [m] (None: the default).

    Raises:
        InputError: ``rolling_friction`` is not a finite number >= 0.
    """
    if rolling_friction is None:
        return FloorContact()
    try:
        value = float(rolling_friction)
    except (TypeError, ValueError):
        value = math.nan
    if isinstance(rolling_friction, bool) or not (math.isfinite(value) and value >= 0.0):
        raise InputError(f"rolling_friction must be a finite number >= 0 in [m], got {rolling_friction!r}",
                         option="rolling_friction")
    return FloorContact(rolling=value)
