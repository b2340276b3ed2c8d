"""The robot's own state, in its URDF's terms, and the System's coordinates: both ways.

A simulator or a robot knows its state as the URDF names it: a value per joint (rad or m), and
for a free root its pose and twist in the world. A :class:`~shapeplan.model.system.System`
works in its own coordinates ``q`` (n,), on a Pinocchio model that may differ from the file's
(re-rooted at the ground contact, joints locked, couplings). :func:`urdf_state` reads the file's
view off the System's kinematics; :func:`state_from_urdf` finds the System's state that puts
every link where the file's view says, by Gauss–Newton on Pinocchio's frame Jacobians.

Conventions (the same both ways):

* ``positions[name]``: a revolute or continuous joint's angle [rad] about its axis, a prismatic
  joint's travel [m] along it, both from the joint's origin; a ``spherical`` joint's rotation of
  the child relative to the joint frame (the parent's frame turned by the joint's ``rpy``) as a
  unit quaternion ``(x, y, z, w)``.
* ``velocities[name]``: the rate [rad/s or m/s]; for a ``spherical`` joint the child's angular
  velocity relative to the parent, in the joint frame, (3,) [rad/s].
* ``root_pose``: for a free root, the root link's pose in the world, a 4×4 homogeneous transform
  (or ``(x, y, z, qx, qy, qz, qw)``); ``root_twist``: the root link origin's linear velocity and
  the root's angular velocity, both in world axes, (6,) [m/s, rad/s]. World-rooted files have none.
* The lean is the System's own coordinates (for the bundled ballbot: about y, then about x).
  The System has no yaw: a state turned about the vertical, or not standing on the ground, does
  not fit and is refused with the size of the misfit — unless ``yaw="drop"``, which keeps the
  contact's centre, the tilt of the root's z axis and every link relative to the root, and
  leaves out the turn about the root's own axis and its rate.
* ``urdf_efforts``: an input's share on each joint it acts on [N m or N], in the joint's own
  axis and sign; for a drive the ground model removed (a ``spherical`` joint between body and
  ball), the 3-vector torque on the child (the ball), its reaction on the parent, in the joint
  frame (the body's).
* A ball's or wheel's angle is the System's rolling (``x = r θ``): the file's own angle for the
  contact body (its spin, the ball joint's quaternion) is not used by :func:`state_from_urdf`,
  and :func:`urdf_state` reports the rolling's angle.

A two-wheeler whose wheels steer (``system.differential``) moves in the plane, its heading a
coordinate: the System's methods of the same names map its drive's state instead
(:mod:`shapeplan.model.plane_state`); the functions here keep the planar model's.
"""

from __future__ import annotations

import weakref
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import InputError
from .description import read_description
from .parsed_urdf import Description, Joint

__all__ = ["UrdfState", "urdf_state", "state_from_urdf", "urdf_efforts", "coordinates_of", "independent_reader",
           "check_joint_names", "ROUND_TRIP_TOL"]

#: Largest pose misfit [m or rad] a state may leave in :func:`state_from_urdf` (rounding, not modelling).
ROUND_TRIP_TOL = 1e-9
_MAX_ITERATIONS = 60


@dataclass(frozen=True)
class UrdfState:
    """A robot's state as its URDF names it (module docstring for the conventions).

    Attributes:
        positions: Joint name -> angle [rad], travel [m], or a ``spherical`` joint's quaternion (x, y, z, w).
        velocities: Joint name -> rate [rad/s or m/s], or a ``spherical`` joint's angular velocity (3,).
        root_pose: The free root link's pose in the world, (4, 4); None for a world-rooted file.
        root_twist: Its origin's linear and its angular velocity in world axes, (6,); None likewise.
    """

    positions: dict[str, float | np.ndarray]
    velocities: dict[str, float | np.ndarray]
    root_pose: np.ndarray | None = None
    root_twist: np.ndarray | None = None


#: The file's description of each System, read once (a System's file does not change after loading).
_DESCRIPTIONS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


#: ``coordinates_of``'s reader, Pinocchio's neutral configuration and the origin's u, per System.
_READERS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def _file(system) -> Description:
    if system.path is None:
        raise InputError("the System was not loaded from a URDF file: its joints have no file to name them",
                         option="system")
    description = _DESCRIPTIONS.get(system)
    if description is None:
        description = _DESCRIPTIONS[system] = read_description(system.path)
    return description


def _origin(joint: Joint) -> pin.SE3:
    return pin.SE3(pin.rpy.rpyToMatrix(*np.asarray(joint.rpy, float)), np.asarray(joint.xyz, float))


def _moving_joints(description: Description) -> list[Joint]:
    """The file's joints that move a child (spherical included; floating roots and planar joints excluded)."""
    return [j for j in description.joints.values() if j.type in ("revolute", "continuous", "prismatic", "spherical")]


class _Kinematics:
    """The System's link frames: placements and world-axes velocities at one state."""

    def __init__(self, system):
        self.system, self.model = system, system.model
        self.data = self.model.createData()

    def frame(self, link: str) -> int:
        if not self.model.existFrame(link, pin.BODY):
            raise InputError(f"link '{link}' of the file is not in the System's model (it was merged or dropped)",
                             option="positions")
        return self.model.getFrameId(link, pin.BODY)

    def at(self, q: np.ndarray, dq: np.ndarray) -> None:
        self.q_full = self.system.configuration(q)
        pin.forwardKinematics(self.model, self.data, self.q_full, self.system.P @ dq)
        pin.updateFramePlacements(self.model, self.data)

    def pose(self, link: str) -> pin.SE3:
        return self.data.oMf[self.frame(link)]

    def twist(self, link: str) -> tuple[np.ndarray, np.ndarray]:
        """(linear velocity of the link origin, angular velocity), both in world axes."""
        motion = pin.getFrameVelocity(self.model, self.data, self.frame(link), pin.LOCAL_WORLD_ALIGNED)
        return np.array(motion.linear), np.array(motion.angular)


def urdf_state(system, q, dq) -> UrdfState:
    """The file's view of the System's state ``q``, ``q̇`` (n,) each: joint values and rates, root pose and twist."""
    q, dq = _vector(q, system.n, "q"), _vector(dq, system.n, "dq")
    description = _file(system)
    kin = _Kinematics(system)
    kin.at(q, dq)
    return _file_view(kin, description, system.model_info.root == "floating")


def _file_view(kin: _Kinematics, description: Description, floating: bool, root: str | None = None) -> UrdfState:
    """The file's joint values and rates, and its root's (or link ``root``'s) pose and twist, off a model's frames."""
    positions, velocities = {}, {}
    for joint in _moving_joints(description):
        T_p, T_c = kin.pose(joint.parent), kin.pose(joint.child)
        (v_p, w_p), (v_c, w_c) = kin.twist(joint.parent), kin.twist(joint.child)
        T_j = T_p * _origin(joint)
        relative = T_j.inverse() * T_c
        R_j = T_j.rotation
        axis = np.asarray(joint.axis, float)
        if joint.type == "spherical":
            positions[joint.name] = pin.Quaternion(relative.rotation).coeffs().copy()
            velocities[joint.name] = R_j.T @ (w_c - w_p)
        elif joint.type == "prismatic":
            positions[joint.name] = float(axis @ relative.translation)
            velocities[joint.name] = float(axis @ (R_j.T @ (v_c - v_p - _cross(w_p, T_c.translation - T_p.translation))))
        else:
            angle = float(axis @ pin.log3(relative.rotation))
            positions[joint.name] = _unwrapped(kin, joint, angle)
            velocities[joint.name] = float(axis @ (R_j.T @ (w_c - w_p)))
    if not floating:
        return UrdfState(positions, velocities)
    root = description.root if root is None else root
    v, w = kin.twist(root)
    return UrdfState(positions, velocities, kin.pose(root).homogeneous.copy(), np.concatenate([v, w]))


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a × b`` of two (3,) vectors (numpy's cross costs ten times more on one pair, in a control loop)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _unwrapped(kin: _Kinematics, joint: Joint, angle: float) -> float:
    """A continuous joint's angle with its turns, where the System's model has the joint itself."""
    model = kin.model
    if joint.type != "continuous" or not model.existJointName(joint.name):
        return angle
    pj = model.joints[model.getJointId(joint.name)]
    if pj.nv != 1:
        return angle
    u = pin.difference(model, pin.neutral(model), kin.q_full)[pj.idx_v]
    turns = round((u - angle) / (2 * np.pi))
    near = angle + 2 * np.pi * turns
    return float(near) if abs(near - u) < 1e-6 else angle


def _independent_dofs(system) -> list[int]:
    """Indices into Pinocchio's velocity of the System's independent coordinates' joints."""
    model, rows = system.model, []
    for name in system.coordinates.independent:
        joint, _, k = name.partition("[")
        rows.append(model.joints[model.getJointId(joint)].idx_v + int(k.rstrip("]") or 0))
    return rows


def _vector(value, n: int, option: str) -> np.ndarray:
    try:
        out = np.asarray(value, float)
    except (TypeError, ValueError):
        raise InputError(f"{option} must be {n} numbers, got {value!r}"[:300], option=option) from None
    if out.shape != (n,) or not np.all(np.isfinite(out)):
        raise InputError(f"{option} must be {n} finite numbers, got shape {out.shape}", option=option)
    return out


def _pose(value) -> pin.SE3:
    """A 4×4 transform or (x, y, z, qx, qy, qz, qw) as an SE3."""
    a = np.asarray(value, float)
    if a.shape == (4, 4) and np.all(np.isfinite(a)):
        R = a[:3, :3]
        if np.abs(R.T @ R - np.eye(3)).max() > 1e-9 or np.linalg.det(R) < 0:
            raise InputError("root_pose's rotation is not a rotation matrix", option="root_pose")
        return pin.SE3(R, a[:3, 3])
    if a.shape == (7,) and np.all(np.isfinite(a)):
        quaternion = a[3:]
        if abs(np.linalg.norm(quaternion) - 1.0) > 1e-9:
            raise InputError("root_pose's quaternion (qx, qy, qz, qw) is not a unit quaternion", option="root_pose")
        return pin.SE3(pin.Quaternion(quaternion[3], *quaternion[:3]).toRotationMatrix(), a[:3])
    raise InputError(f"root_pose must be a 4x4 transform or (x, y, z, qx, qy, qz, qw), got shape {a.shape}",
                     option="root_pose")


def _joint_motion(joint: Joint, value, rate) -> tuple[pin.SE3, np.ndarray, np.ndarray]:
    """The joint's motion in its frame, and the child's angular and linear velocity relative to it (joint axes)."""
    axis = np.asarray(joint.axis, float)
    if joint.type == "spherical":
        quaternion = np.asarray(value, float)
        if quaternion.shape != (4,) or abs(np.linalg.norm(quaternion) - 1.0) > 1e-9:
            raise InputError(f"joint '{joint.name}' is spherical: its position is a unit quaternion (x, y, z, w), "
                             f"got {value!r}", option="positions")
        w = np.asarray(rate, float)
        if w.shape != (3,):
            raise InputError(f"joint '{joint.name}' is spherical: its velocity is an angular velocity (3,) [rad/s]",
                             option="velocities")
        R = pin.Quaternion(quaternion[3], *quaternion[:3]).toRotationMatrix()
        return pin.SE3(R, np.zeros(3)), w, np.zeros(3)
    value, rate = float(value), float(rate)
    if joint.type == "prismatic":
        return pin.SE3(np.eye(3), axis * value), np.zeros(3), axis * rate
    return pin.SE3(pin.exp3(axis * value), np.zeros(3)), axis * rate, np.zeros(3)


def _file_links(system, description: Description, positions: Mapping, velocities: Mapping, root_pose, root_twist):
    """Every link's pose and (linear, angular) world velocity as the file's view composes them from the root."""
    floating = system.model_info.root == "floating"
    if floating:
        if root_pose is None:
            raise InputError(f"{system.name} has a free root: give root_pose (and root_twist) of link "
                             f"'{description.root}'", option="root_pose")
        root = _pose(root_pose)
        twist = np.zeros(6) if root_twist is None else np.asarray(root_twist, float)
        if twist.shape != (6,) or not np.all(np.isfinite(twist)):
            raise InputError("root_twist must be 6 finite numbers: linear velocity then angular velocity [m/s, rad/s]",
                             option="root_twist")
    else:
        root, twist = pin.SE3.Identity(), np.zeros(6)
    links = {description.root: (root, twist[:3], twist[3:])}
    held = system.model_info.locked  # a locked joint the mapping does not name is where the System holds it
    children = {}
    for joint in description.joints.values():
        children.setdefault(joint.parent, []).append(joint)
    stack = [description.root]
    while stack:
        parent = stack.pop()
        T_p, v_p, w_p = links[parent]
        for joint in children.get(parent, ()):
            T_j = T_p * _origin(joint)
            if joint.type in ("revolute", "continuous", "prismatic", "spherical"):
                rest = held[joint.name] if joint.name in held and joint.type != "spherical" else _rest(joint)
                motion, w_rel, v_rel = _joint_motion(joint, positions.get(joint.name, rest),
                                                     velocities.get(joint.name, _rest_rate(joint)))
            else:
                motion, w_rel, v_rel = pin.SE3.Identity(), np.zeros(3), np.zeros(3)
            T_c = T_j * motion
            w_c = w_p + T_j.rotation @ w_rel
            v_c = v_p + _cross(w_p, T_c.translation - T_p.translation) + T_j.rotation @ v_rel
            links[joint.child] = (T_c, v_c, w_c)
            stack.append(joint.child)
    return links


def _rest(joint: Joint):
    return np.array([0.0, 0.0, 0.0, 1.0]) if joint.type == "spherical" else 0.0


def _rest_rate(joint: Joint):
    return np.zeros(3) if joint.type == "spherical" else 0.0


def state_from_urdf(system, positions: Mapping, velocities: Mapping | None = None, *, root_pose=None,
                    root_twist=None, yaw: str = "refuse") -> tuple[np.ndarray, np.ndarray]:
    """The System's Pinocchio configuration (nq,) and velocity (nv,) of a state the file's way.

    Joints the file has and the mapping does not give are at 0 (rest), or where the System holds
    them if it locks them; joints the mapping names must be the file's. The contact body's own
    angle is the System's rolling (module docstring).

    Args:
        yaw: What to do with a free root turned about the vertical, which the System does not
            model: ``"refuse"`` (the default: an InputError gives the misfit) or ``"drop"``: keep
            where the contact is on the ground, the tilt of the root's z axis and every link's
            pose relative to the root, and their rates; the turn about the root's own z axis and
            its rate, and how far the contact sinks into the floor, are left out (what a
            simulator's free body, which always spins and sinks a little, needs).

    Raises:
        InputError: A name is not a joint of the file, a value has the wrong form, or the state
            does not fit the System (turned about the vertical, off the ground) by more than
            :data:`ROUND_TRIP_TOL`; the message says by how much and where.
    """
    description = _file(system)
    velocities = {} if velocities is None else velocities
    check_joint_names(description, positions, velocities)
    if yaw not in ("refuse", "drop"):
        raise InputError(f"yaw must be 'refuse' or 'drop', got {yaw!r}", option="yaw")
    links = _file_links(system, description, positions, velocities, root_pose, root_twist)
    rolling = _rolling_links(system, description)
    targets = [link for link in links if link not in rolling and system.model.existFrame(link, pin.BODY)]
    free = yaw == "drop" and system.model_info.root == "floating"
    goals = _yaw_free_goals(system, description, targets, links) if free else [("pose", t, links[t]) for t in targets]
    kin = _Kinematics(system)
    q = _fit_positions(system, kin, goals)
    dq = _fit_velocities(system, kin, goals, q)
    return system.configuration(q), system.P @ dq


def check_joint_names(description: Description, positions, velocities) -> None:
    """InputError unless ``positions`` and ``velocities`` are mappings naming only the file's joints."""
    for option, mapping in (("positions", positions), ("velocities", velocities)):
        if not isinstance(mapping, Mapping):
            raise InputError(f"{option} must be a mapping joint name -> value, got {type(mapping).__name__}",
                             option=option)
        unknown = sorted(set(mapping) - set(description.joints))
        if unknown:
            raise InputError(f"{option} names joints that {description.path.name} does not have: {', '.join(unknown)}",
                             option=option)


def _yaw_free_goals(system, description: Description, targets: list[str], links: dict) -> list[tuple]:
    """Goals that a turn about the vertical leaves as they are: the contact's centre, the root's tilt, the
    other links relative to the root."""
    root = description.root
    contact = [link for link in (system.model_info.ground.links if system.model_info.ground else ())
               if link in links and system.model.existFrame(link, pin.BODY)]
    centre = contact or [root]
    point = (np.mean([links[c][0].translation for c in centre], axis=0), np.mean([links[c][1] for c in centre], axis=0))
    goals = [("point", tuple(centre), point), ("tilt", root, links[root])]
    goals += [("relative", link, (links[root], links[link])) for link in targets if link != root]
    return goals


def _rolling_links(system, description: Description) -> set[str]:
    """Links whose angle is the System's rolling: the ground contact's, and those a coupled joint turns."""
    rolling = set(system.model_info.ground.links) if system.model_info.ground is not None else set()
    model, independent = system.model, {name.split("[")[0] for name in system.coordinates.independent}
    followers = [j for j in description.joints.values() if model.existJointName(j.name) and j.name not in independent
                 and model.joints[model.getJointId(j.name)].nv == 1]
    children = {}
    for joint in description.joints.values():
        children.setdefault(joint.parent, []).append(joint.child)
    stack = [j.child for j in followers] + list(rolling)
    while stack:
        link = stack.pop()
        if link not in rolling or link in {j.child for j in followers}:
            rolling.add(link)
            stack.extend(children.get(link, ()))
    return rolling


def _fit_positions(system, kin: "_Kinematics", goals: list[tuple]) -> np.ndarray:
    """Gauss–Newton on q (n,) for the goals (a link's pose, a point, a tilt, a pose relative to the root)."""
    q = np.zeros(system.n)
    for _ in range(_MAX_ITERATIONS):
        r, J = _position_rows(system, kin, goals, q)
        step = np.linalg.lstsq(J, r, rcond=None)[0]
        q = q + step
        if np.abs(step).max() < 1e-14:
            break
    r, _ = _position_rows(system, kin, goals, q)
    misfit = float(np.abs(r).max())
    if misfit > ROUND_TRIP_TOL:
        sizes = [(float(np.abs(part).max()), goal[1]) for goal, part in zip(goals, _split_rows(goals, r))]
        worst = max(sizes)[1]
        raise InputError(
            f"the state does not fit {system.name}: link '{worst if isinstance(worst, str) else worst[0]}' stays "
            f"{misfit:.3g} (m or rad) from where the state puts it. The System has no yaw and stands on the ground: "
            "give the pose at the height it stands at, and turned back about the vertical to face the System's x "
            "axis, or pass yaw='drop'", option="root_pose")
    return q


def _goal_width(goal) -> int:
    return {"pose": 6, "point": 2, "tilt": 3, "relative": 6}[goal[0]]


def _split_rows(goals, r):
    out, k = [], 0
    for goal in goals:
        out.append(r[k : k + _goal_width(goal)])
        k += _goal_width(goal)
    return out


def _position_rows(system, kin: "_Kinematics", goals: list[tuple], q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The goals' residuals and their Jacobians in q (first order: T(q) exp(J P δq) = T(q + δq))."""
    kin.at(q, np.zeros(system.n))
    model, data, P = system.model, kin.data, system.P
    pin.computeJointJacobians(model, data, kin.q_full)
    local = lambda link: pin.getFrameJacobian(model, data, kin.frame(link), pin.LOCAL) @ P  # noqa: E731
    world = lambda link: pin.getFrameJacobian(model, data, kin.frame(link), pin.LOCAL_WORLD_ALIGNED) @ P  # noqa: E731
    rows, residuals = [], []
    for kind, link, target in goals:
        if kind == "pose":
            residuals.append(pin.log6(kin.pose(link).inverse() * target[0]).vector)
            rows.append(local(link))
        elif kind == "point":  # on the ground: a simulator's contact may sink a little into the floor
            residuals.append((target[0] - np.mean([kin.pose(c).translation for c in link], axis=0))[:2])
            rows.append(np.mean([world(c)[:2] for c in link], axis=0))
        elif kind == "tilt":
            z = kin.pose(link).rotation[:, 2]
            residuals.append(target[0].rotation[:, 2] - z)
            rows.append(-pin.skew(z) @ world(link)[3:])
        else:  # the link's pose relative to the root
            root = goals[1][1]
            relative = kin.pose(root).inverse() * kin.pose(link)
            residuals.append(pin.log6(relative.inverse() * (target[0][0].inverse() * target[1][0])).vector)
            rows.append(local(link) - relative.inverse().action @ local(root))
    return np.concatenate(residuals), np.vstack(rows)


def _fit_velocities(system, kin: "_Kinematics", goals: list[tuple], q: np.ndarray) -> np.ndarray:
    """q̇ (n,) for the goals' rates (linear least squares on the frame Jacobians)."""
    kin.at(q, np.zeros(system.n))
    model, data, P = system.model, kin.data, system.P
    pin.computeJointJacobians(model, data, kin.q_full)
    world = lambda link: pin.getFrameJacobian(model, data, kin.frame(link), pin.LOCAL_WORLD_ALIGNED) @ P  # noqa: E731
    rows, rhs = [], []
    for kind, link, target in goals:
        if kind == "pose":
            rows.append(world(link))
            rhs.append(np.concatenate([target[1], target[2]]))
        elif kind == "point":
            rows.append(np.mean([world(c)[:2] for c in link], axis=0))
            rhs.append(target[1][:2])
        elif kind == "tilt":  # the angular velocity but its part about the root's own z axis
            z = kin.pose(link).rotation[:, 2]
            across = np.eye(3) - np.outer(z, z)
            rows.append(across @ world(link)[3:])
            rhs.append(across @ target[2])
        else:  # the link's twist relative to the root, in the root's axes (a turn about the vertical leaves it)
            root = goals[1][1]
            (T_r, v_r, w_r), (T_l, v_l, w_l) = target
            J_r, J_l = world(root), world(link)
            R_r = kin.pose(root).rotation
            offset = pin.skew(kin.pose(link).translation - kin.pose(root).translation)
            rows.append(np.vstack([R_r.T @ (J_l[:3] - J_r[:3] + offset @ J_r[3:]), R_r.T @ (J_l[3:] - J_r[3:])]))
            rhs.append(np.concatenate([T_r.rotation.T @ (v_l - v_r - np.cross(w_r, T_l.translation - T_r.translation)),
                                       T_r.rotation.T @ (w_l - w_r)]))
    A, b = np.vstack(rows), np.concatenate(rhs)
    dq = np.linalg.lstsq(A, b, rcond=None)[0]
    misfit = float(np.abs(A @ dq - b).max())
    if misfit > ROUND_TRIP_TOL * max(1.0, float(np.abs(b).max())):
        raise InputError(f"the velocities do not fit {system.name}: a link's twist misses by {misfit:.3g} "
                         "(m/s or rad/s); the System has no yaw rate (yaw='drop' leaves it out) and its contact "
                         "rolls without slipping", option="velocities")
    return dq


def urdf_efforts(system, tau, q=None) -> dict[str, float | np.ndarray]:
    """The inputs ``tau`` (m,) as efforts on the file's joints: joint name -> N m or N (or a 3-vector).

    A joint the System's model keeps gets its row of the actuation (``B_full τ``). A drive joint
    the ground model replaced (the body-ball ``spherical`` joint, a gimbal's revolute joints) gets
    the torque between its child and its parent that applies the same generalized force: found
    from Pinocchio's frame Jacobians at the state ``q`` (n,) (default the System's origin, upright),
    and expressed in the joint frame — for a ballbot whose model drives the ball about world
    axes, the body-frame vector depends on the lean, which is why ``q`` is asked.
    """
    tau = _vector(tau, system.m, "tau")
    q = np.zeros(system.n) if q is None else _vector(q, system.n, "q")
    description, model = _file(system), system.model
    force = system.B_full @ tau  # generalized force on the model's velocities
    efforts: dict[str, float | np.ndarray] = {}
    remaining = force.copy()
    for joint in _moving_joints(description):
        if model.existJointName(joint.name) and model.joints[model.getJointId(joint.name)].nv == 1:
            index = model.joints[model.getJointId(joint.name)].idx_v
            if np.any(system.B_full[index]):
                efforts[joint.name] = float(force[index])
                remaining[index] = 0.0
    replaced = [j for j in _moving_joints(description) if not model.existJointName(j.name)
                and model.existFrame(j.parent, pin.BODY) and model.existFrame(j.child, pin.BODY)]
    if not replaced or np.abs(remaining).max() <= 1e-12 * max(1.0, float(np.abs(force).max())):
        return efforts
    kin = _Kinematics(system)
    kin.at(q, np.zeros(system.n))
    pin.computeJointJacobians(model, kin.data, kin.q_full)
    columns, layout = [], []
    for joint in replaced:
        J = (pin.getFrameJacobian(model, kin.data, kin.frame(joint.child), pin.LOCAL_WORLD_ALIGNED)[3:]
             - pin.getFrameJacobian(model, kin.data, kin.frame(joint.parent), pin.LOCAL_WORLD_ALIGNED)[3:])
        R_j = (kin.pose(joint.parent) * _origin(joint)).rotation
        basis = R_j if joint.type == "spherical" else R_j @ np.asarray(joint.axis, float)[:, None]
        columns.append(J.T @ basis)  # generalized force per torque component (joint axes)
        layout.append((joint, basis.shape[1]))
    # on the independent coordinates' joints only: a follower (the ball's rotation, which the model
    # carries as a gimbal turned by the rolling) has an orientation the ball's symmetry makes arbitrary
    rows = _independent_dofs(system)
    A = np.hstack(columns)[rows]
    solution = np.linalg.lstsq(A, remaining[rows], rcond=None)[0]
    misfit = float(np.abs(A @ solution - remaining[rows]).max())
    if misfit > 1e-9 * max(1.0, float(np.abs(force).max())):
        raise InputError(f"{system.name}'s inputs are not a torque across joint(s) "
                         f"{', '.join(j.name for j in replaced)} (misfit {misfit:.3g}): no URDF efforts express them",
                         option="tau")
    k = 0
    for joint, width in layout:
        part = solution[k : k + width]
        k += width
        if np.abs(part).max() > 1e-12 * max(1.0, float(np.abs(solution).max())):
            efforts[joint.name] = part.copy() if joint.type == "spherical" else float(part[0])
    return efforts


def coordinates_of(system, q_full, v_full) -> tuple[np.ndarray, np.ndarray]:
    """The System's coordinates ``q``, ``q̇`` (n,) each of its Pinocchio configuration (nq,) and velocity (nv,).

    Read from the independent coordinates' joints only (a ball or wheel a coupling turns adds
    nothing to them). A continuous joint's turns are not in its (cos, sin): an independent
    continuous joint reads within half a turn of zero.
    """
    model = system.model
    q_full, v_full = np.asarray(q_full, float), np.asarray(v_full, float)
    if q_full.shape != (model.nq,) or v_full.shape != (model.nv,):
        raise InputError(f"the System's Pinocchio configuration is ({model.nq},) and its velocity ({model.nv},), got "
                         f"{q_full.shape} and {v_full.shape}", option="q")
    cached = _READERS.get(system)
    if cached is None:  # the map and the origin's u, once per System (a control loop calls this every period)
        neutral = pin.neutral(model)
        cached = _READERS[system] = (independent_reader(system), neutral,
                                     pin.difference(model, neutral, system.configuration(np.zeros(system.n))))
    read, neutral, u0 = cached
    u = pin.difference(model, neutral, q_full)
    return read @ (u - u0), read @ v_full


def independent_reader(system) -> np.ndarray:
    """R (n, nv) with ``q = R (u − u0)``, ``q̇ = R v``, from the independent coordinates' joints alone."""
    S = np.eye(system.model.nv)[_independent_dofs(system)]
    return np.linalg.solve(S @ system.P, S)
