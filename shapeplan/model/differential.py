"""A two-wheeler in the plane: heading, pitch and both wheels, rolling without slip or side slip.

Two coaxial wheels, each with its own motor, steer by driving their wheels differently. On the
ground the robot's configuration is the axle midpoint ``(x, y)`` [m], the heading ``ψ`` [rad]
(the forward direction ``(cos ψ, sin ψ)``), the body's pitch ``θ`` about the axle [rad] and the
wheel angles ``φ_j`` [rad] (each the file's wheel joint, relative to the body). The contact
holds the axle at the wheel radius ``r`` above the floor, level (holonomic: no height and no roll
coordinate), and makes the wheels roll without slip and the axle move without side slip
(nonholonomic: a velocity constraint that cannot be integrated to one on the configuration):

    ẋ = s cos ψ,   ẏ = s sin ψ,   ψ̇ = ω,   φ̇_j = σ_j ((s − d_j ω) / r − θ̇),

with the independent velocities ``ν = (s, ω, θ̇)``: forward speed [m/s], yaw rate and pitch rate
[rad/s]; ``d_j`` [m] is wheel j's offset along the axle ``a`` (left positive) from the midpoint
and ``σ_j = ±1`` its joint axis along or against ``a``. So ``v = G(ψ) ν`` on Pinocchio's joint
velocities, and the constrained dynamics are Lagrange–d'Alembert's projection

    M_ν(θ) ν̇ + b(θ, ν) = B_ν τ,   M_ν = Gᵀ M G,   b = Gᵀ (M Ġ ν + C v + g) = Gᵀ RNEA(q, G ν, Ġ ν),

with ``τ`` the two wheel torques [N m] (each about ``a``, forward positive, on the wheel against
the body), ``B_ν = Gᵀ S``. Every term is Pinocchio's (CRBA and RNEA on the file's own tree) with
``G`` and ``Ġ ν`` from the model's kinematics: the wheels' offsets are their joints' placements
on the axle frame. The dynamics do not depend on ``x, y, ψ`` (the floor is the same everywhere
and in every direction) nor on ``φ_j`` (the loader makes each wheel's mass symmetric about its
axle, :mod:`shapeplan.model.cad_offsets`), so they are evaluated at ``x = y = ψ = 0``; the
checker measures both facts (:mod:`shapeplan.properties.differential`).

A floor that resists the rolling (:meth:`DifferentialDrive.with_rolling_resistance`, MuJoCo's
convention as in :mod:`shapeplan.model.rolling_resistance`) adds ``Q_r(ν)`` to the right-hand
side: each wheel meets the law's force at its own contact speed ``s − d_j ω`` with its own share
of the weight, so a turn in place is resisted too.

The model is built on the planar System's tree (:mod:`shapeplan.model.ground`): the generated
translation along the heading is replaced by ``x``, ``y`` and a heading joint above it
(Pinocchio's ``appendModel``), so every link, inertia, locked joint and CAD fix of the file is
exactly the planar model's. The combination of rows the motors cannot push, ``n ν``-row with
``n B_ν = 0`` (``n ∝ (r, 0, 1)``: the reaction of the wheel torques on the body), is the pitch
zero dynamics the planner inverts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import InputError, ModelError
from ..formatting import plural
from .joint_space import JointSpaceDynamics
from .rolling_resistance import RollingResistance

__all__ = ["DifferentialDrive", "Wheel", "build_differential"]

#: Names of the joints that place the axle on the floor.
PLANE_X, PLANE_Y, HEADING = "plane_x", "plane_y", "heading"


@dataclass(frozen=True)
class Wheel:
    """One wheel of the axle.

    Attributes:
        joint: The file's joint that turns it (its motor).
        sign: ``+1`` if the joint's axis points along the axle axis ``a`` (left), ``-1`` against.
        offset_m: Its centre's offset from the axle midpoint along ``a`` [m] (left positive).
        effort_limit: The motor's rating [N m] (the joint's ``<limit effort>``; inf if none).
    """

    joint: str
    sign: float
    offset_m: float
    effort_limit: float


class DifferentialDrive:
    """The constrained dynamics of a two-wheeler (module docstring).

    Args:
        model: The file's tree on the floor: ``plane_x``, ``plane_y``, ``heading``, then the planar
            model (its ground translation locked at 0), built by :func:`build_differential`.
        wheels: The two wheels, left first (largest ``offset_m``).
        radius: Wheel radius ``r`` [m].
        heading_offset: World heading [rad] of the forward direction at ``heading = 0`` (the planar
            model's heading ``h``).
        theta_eq: The upright pitch [rad] (the planar System's equilibrium).
        lean: Name of the pitch joint.

    Attributes:
        track_m: Distance between the wheel centres [m].
        B_nu: Input map on ``ν``, (3, 2): ``B_nu @ τ`` are the generalized forces of the wheel torques.
        unactuated: The row ``n`` (3,) with ``n @ B_nu = 0``, scaled so that its pitch entry is 1.
        effort_limits: Each wheel's rating [N m], (2,).
        input_names: The wheel joints, left then right.
    """

    def __init__(self, model: pin.Model, wheels: tuple[Wheel, Wheel], radius: float, heading_offset: float,
                 theta_eq: float, lean: str, resistance: tuple[float, float] | None = None):
        self.model, self.wheels, self.radius = model, wheels, float(radius)
        self.heading_offset, self.theta_eq, self.lean = float(heading_offset), float(theta_eq), lean
        self.track_m = abs(wheels[0].offset_m - wheels[1].offset_m)
        self.input_names = tuple(w.joint for w in wheels)
        self.effort_limits = np.array([w.effort_limit for w in wheels])
        self._index = {name: model.joints[model.getJointId(name)].idx_v for name in
                       (PLANE_X, PLANE_Y, HEADING, lean, *self.input_names)}
        self._S = np.zeros((model.nv, 2))
        for k, w in enumerate(wheels):
            self._S[self._index[w.joint], k] = w.sign
        G0 = self.velocity_map(0.0)
        self._reference = JointSpaceDynamics(model, G0, self._u_at_rest())
        self.B_nu = G0.T @ self._S
        n = np.linalg.svd(self.B_nu.T)[2][-1]
        self.unactuated = n / n[2]
        self._B_pinv_t = np.ascontiguousarray(np.linalg.pinv(self.B_nu).T)
        # one configuration at a time (a plant's and a controller's step): Pinocchio's own calls, no batching
        self._G0 = np.ascontiguousarray(G0)
        self._G0t = np.ascontiguousarray(G0.T)
        self._data = model.createData()
        self._q = pin.neutral(model)
        self._iq_lean = model.joints[model.getJointId(lean)].idx_q
        self._turn = np.zeros(model.nv)
        self._turn[self._index[PLANE_X]], self._turn[self._index[PLANE_Y]] = -math.sin(heading_offset), \
            math.cos(heading_offset)
        #: ``(coefficient [m], speed scale [m/s])`` of the floor's rolling resistance, or None (rolls freely).
        self.resistance_law = resistance
        #: Each wheel's rolling-resistance law (:class:`~.rolling_resistance.RollingResistance`), or ().
        self.resistance = () if not resistance or not resistance[0] else tuple(
            RollingResistance(resistance[0], self.radius, load, resistance[1]) for load in self.wheel_loads())

    # ------------------------------------------------------------------ kinematics
    def velocity_map(self, psi: float) -> np.ndarray:
        """``G(ψ)`` (nv, 3): Pinocchio's joint velocities ``v = G ν`` at heading joint angle ``psi`` [rad]."""
        G = np.zeros((self.model.nv, 3))
        i = self._index
        heading = psi + self.heading_offset
        G[i[PLANE_X], 0], G[i[PLANE_Y], 0] = math.cos(heading), math.sin(heading)
        G[i[HEADING], 1] = 1.0
        G[i[self.lean], 2] = 1.0
        r = self.radius
        for w in self.wheels:
            G[i[w.joint]] = w.sign * np.array([1.0 / r, -w.offset_m / r, -1.0])
        return G

    def velocity_bias(self, psi: float, nu: np.ndarray) -> np.ndarray:
        """``Ġ ν`` (nv,): the joint accelerations of a motion with ``ν̇ = 0`` (the turning of ``ẋ, ẏ``)."""
        a = np.zeros(self.model.nv)
        heading = psi + self.heading_offset
        s, w = nu[0], nu[1]
        a[self._index[PLANE_X]], a[self._index[PLANE_Y]] = -math.sin(heading) * s * w, math.cos(heading) * s * w
        return a

    def _u_at_rest(self) -> np.ndarray:
        u = np.zeros(self.model.nv)
        u[self._index[self.lean]] = self.theta_eq
        return u

    def configuration(self, x: float, y: float, psi: float, theta: float, wheel_angles=(0.0, 0.0)) -> np.ndarray:
        """Pinocchio's configuration (nq,) of a pose: axle midpoint [m], heading joint, pitch and wheel angles [rad].

        ``psi`` is the world heading [rad] (the heading joint is ``psi − heading_offset``).
        """
        u = np.zeros(self.model.nv)
        i = self._index
        u[i[PLANE_X]], u[i[PLANE_Y]], u[i[HEADING]], u[i[self.lean]] = x, y, psi - self.heading_offset, theta
        for w, angle in zip(self.wheels, wheel_angles):
            u[i[w.joint]] = angle
        return self._reference.chart.single(u)

    def wheel_loads(self) -> np.ndarray:
        """Each wheel's share of the robot's weight at rest [N], (2,) (left, right): the lever rule on the axle.

        The COM's offset ``c`` along the axle from the midpoint, upright, splits the weight ``W``
        as ``W (c − d_r) / (d_l − d_r)`` and ``W (d_l − c) / (d_l − d_r)``.
        """
        data = self.model.createData()
        com = pin.centerOfMass(self.model, data, self.configuration(0.0, 0.0, self.heading_offset, self.theta_eq))
        weight = sum(inertia.mass for inertia in self.model.inertias) * float(np.linalg.norm(self.model.gravity.linear))
        across = float(-math.sin(self.heading_offset) * com[0] + math.cos(self.heading_offset) * com[1])
        left, right = (w.offset_m for w in self.wheels)
        return weight * np.array([across - right, left - across]) / (left - right)

    def resistance_force(self, nu) -> np.ndarray:
        """The floor's rolling resistance as generalized forces on ``ν``: (N, 3) for velocities (N, 3), 0 without it.

        Wheel ``j`` rolls at its contact's speed ``v_j = s − d_j ω`` and meets the force
        ``f_j(v_j)`` of :class:`~.rolling_resistance.RollingResistance` with its own load; its
        power ``f_j v_j`` gives the generalized force ``f_j (1, −d_j, 0)`` (no pitch part: the
        floor's torque on the wheel turns the robot's momentum as a force at the contact does).
        """
        nu = np.atleast_2d(np.asarray(nu, float))
        out = np.zeros((nu.shape[0], 3))
        for w, law in zip(self.wheels, self.resistance):
            f = law.force((nu[:, 0] - w.offset_m * nu[:, 1])[:, None])[:, 0]
            out[:, 0] += f
            out[:, 1] -= w.offset_m * f
        return out

    def _resistance_one(self, nu) -> np.ndarray:
        """:meth:`resistance_force` at one velocity (3,), for loops."""
        out = np.zeros(3)
        for w, law in zip(self.wheels, self.resistance):
            f = law.force_along(float(nu[0] - w.offset_m * nu[1]))
            out[0] += f
            out[1] -= w.offset_m * f
        return out

    def with_rolling_resistance(self, coefficient: float, speed_scale: float) -> "DifferentialDrive":
        """The same drive on a floor that resists each wheel's rolling (:meth:`resistance_force`); 0 rolls freely.

        ``coefficient`` [m] is MuJoCo's (a torque ``coefficient × N_j`` against wheel ``j``'s
        rolling, ``N_j`` its share of the weight, :meth:`wheel_loads`), smooth through rest below
        ``speed_scale`` [m/s] (:mod:`shapeplan.model.rolling_resistance`).
        """
        twin = DifferentialDrive(self.model, self.wheels, self.radius, self.heading_offset, self.theta_eq, self.lean,
                                 (float(coefficient), float(speed_scale)) if coefficient else None)
        loads = [law.normal_force for law in twin.resistance]
        if loads and min(loads) < 0.0:
            raise InputError(f"the robot's centre of mass lies outside its track (wheel loads {loads[0]:.4g} N and "
                             f"{loads[1]:.4g} N at rest): it tips over sideways, and a floor's rolling resistance "
                             "has no load to act on", option="rolling_resistance")
        return twin

    def wheel_angles(self, sigma, psi, theta) -> np.ndarray:
        """The wheel joints' angles [rad], (N, 2) (left, right), after driving the arc length ``sigma`` [m] to
        heading ``psi`` and pitch ``theta`` [rad] (each (N,)) from all zero: ``σ_j ((σ − d_j ψ) / r − θ)``, the
        rolling constraint integrated (it is integrable along any motion, as ``σ`` and ``ψ`` are)."""
        sigma, psi, theta = (np.atleast_1d(np.asarray(a, float)) for a in (sigma, psi, theta))
        r = self.radius
        return np.column_stack([w.sign * ((sigma - w.offset_m * psi) / r - theta) for w in self.wheels])

    def joint_velocities(self, psi: float, nu: np.ndarray) -> np.ndarray:
        """Pinocchio's joint velocities (nv,) of ``ν`` (3,) at world heading ``psi`` [rad]."""
        return self.velocity_map(psi - self.heading_offset) @ nu

    # ------------------------------------------------------------------ dynamics
    def mass(self, theta: float) -> np.ndarray:
        """``M_ν(θ)`` (3, 3) [kg, kg m, kg m^2]."""
        return self.masses(np.array([theta]))[0]

    def masses(self, theta: np.ndarray) -> np.ndarray:
        """``M_ν`` at each pitch of ``theta`` (N,), (N, 3, 3)."""
        theta = np.asarray(theta, float)
        return self._reference.mass_matrices(self._configurations(theta))

    def _configurations(self, theta: np.ndarray) -> np.ndarray:
        C = np.zeros((theta.shape[0], 3))
        C[:, 2] = theta - self.theta_eq
        return self._reference.configurations(C)

    def inverse(self, theta: np.ndarray, nu: np.ndarray, dnu: np.ndarray) -> np.ndarray:
        """``M_ν ν̇ + b`` (N, 3) [N, N m, N m] at pitches (N,), velocities and accelerations (N, 3): one batched RNEA.

        Row 0 is the force along the heading, row 1 the torque about the vertical, row 2 the
        torque about the axle; along a motion they equal ``B_ν τ``. With a floor that resists the
        rolling, its force is on the other side: ``M_ν ν̇ + b − Q_r(ν)`` (:meth:`resistance_force`).
        """
        theta, nu, dnu = np.atleast_1d(theta), np.atleast_2d(nu), np.atleast_2d(dnu)
        G = self._reference.P
        i = self._index
        A = dnu @ G.T
        turn = nu[:, 0] * nu[:, 1]  # Ġ ν at heading 0: ẍ, ÿ from the turning of (cos ψ, sin ψ) s
        A[:, i[PLANE_X]] -= math.sin(self.heading_offset) * turn
        A[:, i[PLANE_Y]] += math.cos(self.heading_offset) * turn
        forces = self._reference.rnea(self._configurations(theta), nu @ G.T, A) @ G
        return forces - self.resistance_force(nu) if self.resistance else forces

    def bias(self, theta: float, nu: np.ndarray) -> np.ndarray:
        """``b(θ, ν)`` (3,): the generalized forces at ``ν̇ = 0`` (gravity, centrifugal, Coriolis)."""
        return self.inverse(np.array([theta]), np.asarray(nu, float)[None], np.zeros((1, 3)))[0]

    def inverse_one(self, theta: float, nu: np.ndarray, dnu: np.ndarray) -> np.ndarray:
        """:meth:`inverse` at one state, (3,): one RNEA call, for loops."""
        q = self._q
        q[self._iq_lean] = theta
        a = self._G0 @ dnu + self._turn * (nu[0] * nu[1])
        forces = self._G0t @ pin.rnea(self.model, self._data, q, self._G0 @ nu, a)
        return forces - self._resistance_one(nu) if self.resistance else forces

    def forward(self, theta: float, nu: np.ndarray, tau: np.ndarray, extra: np.ndarray | None = None) -> np.ndarray:
        """``ν̇`` (3,) from the wheel torques ``tau`` (2,) [N m] and optional generalized forces ``extra`` (3,).

        One CRBA and one RNEA (at ``ν̇ = 0``) of the file's tree, projected by ``G``; the floor's
        rolling resistance, if any, is among the forces.
        """
        model, data, q = self.model, self._data, self._q
        q[self._iq_lean] = theta
        f = self.B_nu @ tau - self._G0t @ pin.rnea(model, data, q, self._G0 @ nu, self._turn * (nu[0] * nu[1]))
        if self.resistance:
            f = f + self._resistance_one(nu)
        if extra is not None:
            f = f + extra
        M = (self._G0t @ pin.crba(model, data, q) @ self._G0).tolist()
        return np.array(_solve3(M, f.tolist()))

    def torques(self, generalized: np.ndarray) -> np.ndarray:
        """Wheel torques (N, 2) [N m] that give the generalized forces (N, 3) (exact on the range of ``B_ν``)."""
        return np.atleast_2d(generalized) @ self._B_pinv_t

    def scaled(self, *, mass: float = 1.0, inertia: float = 1.0, com: float = 1.0) -> "DifferentialDrive":
        """The same robot with every body's mass, rotational inertia and COM offset scaled (a plant's mismatch)."""
        model = pin.Model(self.model)
        for j in range(1, model.njoints):
            body = model.inertias[j]
            model.inertias[j] = pin.Inertia(body.mass * mass, body.lever * com, body.inertia * inertia)
        return DifferentialDrive(model, self.wheels, self.radius, self.heading_offset, self.theta_eq, self.lean,
                                 self.resistance_law)  # the floor the same; the loads the scaled robot's

    def to_dict(self) -> dict:
        """The drive for ``check --json``'s ``model.ground``."""
        return {"drive": "differential", "track_m": self.track_m,
                "wheels": [{"joint": w.joint, "offset_m": w.offset_m, "sign": w.sign,
                            "effort_limit": None if not math.isfinite(w.effort_limit) else w.effort_limit}
                           for w in self.wheels]}


def build_differential(model: pin.Model, *, ground_joint: str, lean: str, output_frame: str,
                       wheel_signs: dict[str, float], effort_limits: dict[str, float], radius: float,
                       theta_eq: float, contact_offsets: dict[str, float] | None = None,
                       path=None) -> DifferentialDrive:
    """The two-wheeler of a planar model whose ground translation is ``ground_joint`` (module docstring).

    Args:
        model: The planar System's Pinocchio model (``world -ground_joint-> axle -lean-> body``).
        ground_joint: Its translation along the heading (prismatic, from the world).
        lean: Its pitch joint about the axle.
        output_frame: The axle-centre frame (the midpoint of the wheels).
        wheel_signs: The two wheel joints -> ±1 (axis along or against the axle).
        effort_limits: Each wheel joint's rating [N m].
        radius: Wheel radius [m].
        theta_eq: Upright pitch [rad].
        contact_offsets: Wheel joint -> its tyre's contact along the axle from ``output_frame`` [m]
            (the lean joint's axis); a wheel not in it rolls at its joint's origin.

    Raises:
        ModelError: Not two wheels, or a wheel off the axle.
    """
    if len(wheel_signs) != 2:
        raise ModelError(f"a differential drive has two wheel motors, this axle has {len(wheel_signs)}", path=path)
    heading = _joint_axis(model, model.getJointId(ground_joint))
    heading_offset = math.atan2(heading[1], heading[0])
    # the floor: x, y and the heading, then the planar tree with its own translation held at 0
    floor = pin.Model()
    floor.gravity = model.gravity
    jx = floor.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), PLANE_X)
    jy = floor.addJoint(jx, pin.JointModelPY(), pin.SE3.Identity(), PLANE_Y)
    jz = floor.addJoint(jy, pin.JointModelRZ(), pin.SE3.Identity(), HEADING)
    for j in (jx, jy, jz):
        floor.appendBodyToJoint(j, pin.Inertia.Zero(), pin.SE3.Identity())
    frame = floor.addFrame(pin.Frame("heading_frame", jz, 0, pin.SE3.Identity(), pin.OP_FRAME))
    # at heading 0 the forward direction is the planar model's h: the world heading is the joint's + heading_offset
    joined = pin.appendModel(floor, model, frame, pin.SE3.Identity())
    held = joined.getJointId(ground_joint)
    full = pin.buildReducedModel(joined, [held], pin.neutral(joined))
    data = full.createData()
    q0 = pin.neutral(full)
    pin.framesForwardKinematics(full, data, q0)
    centre = data.oMf[full.getFrameId(output_frame)].translation
    axle = _joint_axis(full, full.getJointId(lean))
    wheels = []
    for name, sign in wheel_signs.items():
        wj = full.getJointId(name)
        d = float(axle @ (data.oMi[wj].translation - centre))
        off = data.oMi[wj].translation - centre - d * axle
        if np.linalg.norm(off) > 1e-9:
            raise ModelError(f"wheel joint '{name}' is {np.linalg.norm(off):.3g} m off the axle line", path=path,
                             element=f"joint '{name}'")
        d = float((contact_offsets or {}).get(name, d))  # turning, a wheel rolls at its tyre, not its joint
        wheels.append(Wheel(name, float(sign), d, float(effort_limits.get(name, math.inf))))
    wheels.sort(key=lambda w: -w.offset_m)
    if wheels[0].offset_m - wheels[1].offset_m < 1e-6:
        raise ModelError("the two wheels of the axle are at the same place: no track to steer with", path=path)
    return DifferentialDrive(full, (wheels[0], wheels[1]), radius, heading_offset, theta_eq, lean)


def _solve3(M: list, f: list) -> list:
    """``M⁻¹ f`` for a 3 × 3 ``M`` (nested lists) by cofactors: a step's solve without numpy's per-call cost."""
    (a, b, c), (d, e, g), (h, i, j) = M
    A, B, C = e * j - g * i, g * h - d * j, d * i - e * h
    det = a * A + b * B + c * C
    inv = ((A, c * i - b * j, b * g - c * e), (B, a * j - c * h, c * d - a * g), (C, b * h - a * i, a * e - b * d))
    return [(r[0] * f[0] + r[1] * f[1] + r[2] * f[2]) / det for r in inv]


def _joint_axis(model: pin.Model, jid: int) -> np.ndarray:
    """World axis (3,) of 1-DoF joint ``jid`` at the neutral configuration, from its motion subspace."""
    data = model.createData()
    v = np.zeros(model.nv)
    v[model.joints[jid].idx_v] = 1.0
    pin.forwardKinematics(model, data, pin.neutral(model), v)
    motion = data.v[jid]
    local = motion.angular if np.linalg.norm(motion.angular) > 0 else motion.linear
    return data.oMi[jid].rotation @ np.asarray(local, float)


#: The warning the planar ground model gives coaxial wheels, which a differential drive replaces.
_PLANAR_WARNING = "on one axle act as one"


def differential_of(system, rerooted, description, drive: str | None):
    """The :class:`DifferentialDrive` of a loaded two-wheeler, or None (the planar model stays).

    A robot gets one when its ground contact is two coaxial wheels, each driven by its own motor
    (the planar model's one input acts on both wheel joints), no other joint moves, and neither
    ``drive="planar"`` nor the sidecar's ``[ground] drive = "planar"`` asks for the planar model.
    The System's ``model_info`` then says so: ``ground.drive`` and ``ground.track_m``, and the
    planar model's warning that yaw is not modelled is replaced.

    Args:
        system: The planar System just built.
        rerooted: The ground model (:class:`~shapeplan.model.ground.Rerooted`), or None.
        description: The re-rooted description (for the wheels' effort limits).
        drive: ``"differential"``, ``"planar"`` or None (differential when the robot can).

    Raises:
        ModelError: ``drive="differential"`` was asked for a robot that cannot steer (says why).
    """
    why = _not_differential(system, rerooted)
    if drive == "planar":
        return None
    if why is not None and drive is None:
        if rerooted is not None and len(rerooted.wheel_signs) == 2:  # a two-wheeler that cannot steer: say why
            _say_why_planar(system, why)
        return None
    if why is not None:
        raise ModelError(f"drive 'differential' needs two coaxial wheels with a motor each: {why}; "
                         "load it with the planar model (drive 'planar', or no [ground] drive)", path=system.path)
    efforts = {j: (description.joints[j].effort or math.inf) for j in rerooted.wheel_signs}  # each motor's rating
    lean = rerooted.generated_joints[1]
    theta_eq = float(system.equilibrium.r[list(system.coordinates.independent).index(lean)])
    return build_differential(system.model, ground_joint=rerooted.generated_joints[0], lean=lean,
                              output_frame=rerooted.output_link, wheel_signs=dict(rerooted.wheel_signs),
                              effort_limits=efforts, radius=rerooted.contact.radius_m, theta_eq=theta_eq,
                              contact_offsets=rerooted.wheel_contact_offsets, path=system.path)


def _not_differential(system, rerooted) -> str | None:
    """Why the robot cannot steer with its wheels (None if it can)."""
    if rerooted is None or rerooted.contact.kind != "wheel":
        return "its ground contact is not wheels"
    if len(rerooted.wheel_signs) != 2:
        return f"it has {len(rerooted.wheel_signs)} wheel joint(s) on the axle"
    if system.n != 2 or system.m != 1:
        extra = [j for j in dict.fromkeys(name.split("[")[0] for name in system.coordinates.independent)
                 if j not in rerooted.generated_joints]
        lock = (f" (lock {', '.join(repr(j) for j in extra)} to let it steer: --lock {','.join(extra)}, or [lock] "
                "in its sidecar)") if extra else ""
        return (f"it has {plural(system.n, 'coordinate')} and {plural(system.m, 'input')} on the ground, not the "
                f"axle's position and the pitch driven by the wheels{lock}")
    sources = system.model_info.input_sources
    if sources and not sources[0].startswith("the ground drive"):  # the file's own input on both wheels
        return f"its one input is {sources[0]}, acting on both wheels as one"
    model, column = system.model, system.B_full[:, 0]
    idle = [j for j in rerooted.wheel_signs if column[model.joints[model.getJointId(j)].idx_v] == 0.0]
    if idle:
        return f"wheel joint(s) {', '.join(idle)} have no motor"
    driven = np.flatnonzero(column)
    if len(driven) != 2:
        return "its input acts on more than the two wheel joints"
    return None


def _say_why_planar(system, why: str) -> None:
    """Add to the planar model's warning that yaw is not modelled why the wheels do not steer."""
    import dataclasses

    info = system.model_info
    warnings = tuple(f"{w}; the wheels do not steer because {why}" if _PLANAR_WARNING in w else w
                     for w in info.warnings)
    system.model_info = dataclasses.replace(info, warnings=warnings)


def steering_info(system) -> None:
    """Say on ``system.model_info`` that its wheels steer: the drive, the track, the warning replaced."""
    import dataclasses

    drive, info = system.differential, system.model_info
    ground = dataclasses.replace(info.ground, drive="differential", track_m=drive.track_m)
    names = " and ".join(f"'{w.joint}'" for w in drive.wheels)
    said = (f"wheels {names} steer the robot (a differential drive, track {drive.track_m:.6g} m): it moves in the "
            "plane, its heading following the path, rolling without slip and without side slip")
    warnings = tuple(said if _PLANAR_WARNING in w else w for w in info.warnings)
    warnings += _plugin_separation(system.urdf_xml, drive.track_m)
    system.model_info = dataclasses.replace(info, ground=ground, warnings=warnings)


def _plugin_separation(urdf_xml: str, track_m: float) -> tuple[str, ...]:
    """A warning when a Gazebo drive plugin's wheel separation is not the track the wheels give (1 % or 1 mm).

    The plugin's number is what its odometry and velocity commands use; the model's track is
    where the tyres touch the floor. A file whose two differ drives one robot and simulates another.
    """
    import xml.etree.ElementTree as ET

    from .urdf_joints import plugin_wheel_separations

    try:
        root = ET.fromstring(urdf_xml)
    except ET.ParseError:
        return ()
    return tuple(f"the <gazebo> plugin '{plugin}' says <{tag}>{value:g}</{tag}>, but the wheels touch the floor "
                 f"{track_m:.6g} m apart: the model steers with the wheels' track; a controller that commands with "
                 f"the plugin's number gets {value / track_m:.3g} times the yaw rate it asks for"
                 for plugin, tag, value in plugin_wheel_separations(root)
                 if abs(value - track_m) > max(1e-3, 0.01 * track_m))
