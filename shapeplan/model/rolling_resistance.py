"""Rolling resistance: the torque the floor applies against a rolling ball or wheel, in the System's terms.

The convention is MuJoCo's: a ball or wheel rolling on the floor meets a torque of magnitude
``μ N`` [N m], with ``μ`` the coefficient [m] and ``N`` the normal load [N], opposing its
rolling angular velocity (the part in the ground plane). Rolling without slip at radius ``r``,
that angular velocity is ``ω_t = e_z × v / r`` for the velocity ``v`` of the contact's centre,
and in the System's models the rolling body's angular velocity follows from the centre's
velocity alone (a ball's rolling couplings, a wheel's ``x / r``). The torque's power is then
``−μ N |v| / r``, and its generalized force is that of a ground-plane force on the centre::

    f(ẏ) = −(μ N / r) ẏ / sqrt(|ẏ|² + v_ε²)          Q = Cᵀ f(C q̇)

with ``ẏ = C q̇`` the tracked output's velocity (the centre's, on the ground), (p,). Coulomb's
``ẏ / |ẏ|`` jumps at rest; the regularisation ``v_ε`` (:data:`SPEED_SCALE`, 0.05 m/s) makes the
force a smooth (C^∞) function of the velocity, so the exact planner's spectral representation
and the integrators see no kink when a motion starts or stops. The force is ``μ N / r`` times
``|ẏ| / sqrt(|ẏ|² + v_ε²)``: 0.9969 of it on the ballbot's circle (0.63 m/s), 0.9936 at the
figure8's slowest (0.44 m/s).

The scale is MuJoCo's too, roughly: its soft contact makes the rolling torque grow in
proportion to the rolling speed up to a speed that depends on the robot (measured with the
default contact, about 0.08 m/s on the two-wheeler and 0.42 m/s on the ballbot) and then hold
at ``μ N``. A sharper law (``v_ε`` = 1 mm/s) makes the model's resistance near rest a damper
MuJoCo does not have; on the two-wheeler's line the integral action then chases it in a limit
cycle, and the error at rest grows from 0.12 mm to 0.52 mm, where 0.05 m/s gives 0.0096 mm
(``benchmarks/mujoco_plant.py`` prints the runs at the default).

``N`` is the robot's weight, ``m g``: the load a robot standing on one ball or one axle puts
on the floor at rest. The lean's vertical accelerations change the true load by
``m z̈_com``, below 4e-5 of ``m g`` along the bundled motions' plans; MuJoCo's contact uses its
own normal force.

A cart on a rail, or any robot whose output does not roll a body at one radius, has no rolling
contact: a coefficient other than 0 is refused for it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import InputError

__all__ = ["RollingResistance", "SPEED_SCALE", "checked_coefficient", "rolling_radius", "rolling_resistance_of"]

#: Speed [m/s] below which the resisting force fades to zero (the regularisation ``v_ε``).
SPEED_SCALE = 0.05
#: How closely [relative] a body's rolling must reproduce the output's velocity to be the rolling contact.
_RADIUS_RTOL = 1e-6


@dataclass(frozen=True)
class RollingResistance:
    """The rolling-resistance law of one robot (module docstring).

    Attributes:
        coefficient: ``μ`` [m]: the resisting torque per newton of normal load.
        radius: Rolling radius ``r`` of the ball or wheels [m].
        normal_force: Normal load ``N`` [N]: the robot's weight.
        speed_scale: The regularisation ``v_ε`` [m/s].
    """

    coefficient: float
    radius: float
    normal_force: float
    speed_scale: float = SPEED_SCALE

    @property
    def force_scale(self) -> float:
        """``μ N / r`` [N]: the resisting force on the centre while it rolls."""
        return self.coefficient * self.normal_force / self.radius

    @property
    def torque_scale(self) -> float:
        """``μ N`` [N m]: the resisting torque on the ball or wheels while they roll."""
        return self.coefficient * self.normal_force

    def force(self, velocity) -> np.ndarray:
        """Ground-plane force [N] on the contact's centre at output velocities ``velocity`` [m/s], (p,) or (N, p)."""
        v = np.asarray(velocity, dtype=float)
        speed = np.sqrt(np.sum(v * v, axis=-1, keepdims=True) + self.speed_scale**2)
        return (-self.force_scale) * v / speed

    def force_along(self, speed: float) -> float:
        """:meth:`force` [N] for a contact rolling along one axis at ``speed`` [m/s]: a float, for loops."""
        return -self.force_scale * speed / math.sqrt(speed * speed + self.speed_scale**2)

    def generalized_force(self, C: np.ndarray, dq) -> np.ndarray:
        """``Q = Cᵀ f(C q̇)``, (N, n), from the output map ``C`` (p, n) and velocities ``dq`` (N, n)."""
        return self.force(np.asarray(dq, dtype=float) @ C.T) @ C

    def in_velocity_space(self, C: np.ndarray, P_inv: np.ndarray):
        """The law in a velocity space ``v = P q̇`` (nv,): ``v ↦ P⁺ᵀ Cᵀ f(C P⁺ v)`` (nv,), for one state.

        Its generalized force there does, through ``Pᵀ``, exactly ``Q`` (``Pᵀ P⁺ᵀ = I``): what a
        plant or an observer adds to Pinocchio's joint forces. ``P_inv`` is ``P⁺`` (n, nv).
        """
        read = np.ascontiguousarray(C @ P_inv)
        spread = np.ascontiguousarray(read.T)
        scale, eps2 = -self.force_scale, self.speed_scale**2

        def at(v: np.ndarray) -> np.ndarray:
            y = read @ v
            return spread @ (y * (scale / math.sqrt(float(y @ y) + eps2)))

        return at


def rolling_radius(model: pin.Model, q_full: np.ndarray, P: np.ndarray, output_frame: int) -> float | None:
    """The radius [m] at which a body of ``model`` rolls with the output's centre, or None when none does.

    A body rolls at ``r`` when, for every coordinate, its angular velocity ``ω`` gives the
    centre's ground-plane velocity as ``r ω × e_z`` (rolling without slip), at the
    configuration ``q_full`` (nq,) with ``v_full = P q̇`` (``P`` (nv, n)).
    """
    data = model.createData()
    pin.computeJointJacobians(model, data, q_full)
    pin.updateFramePlacements(model, data)
    world = pin.LOCAL_WORLD_ALIGNED
    v = (pin.getFrameJacobian(model, data, output_frame, world)[:3] @ P)[:2]
    scale = float(np.abs(v).max(initial=0.0))
    if scale <= 0.0:
        return None
    for frame in range(model.nframes):
        if model.frames[frame].type != pin.FrameType.BODY:
            continue
        w = pin.getFrameJacobian(model, data, frame, world)[3:] @ P
        rolled = np.cross(w.T, [0.0, 0.0, 1.0]).T[:2]
        size = float(rolled.ravel() @ rolled.ravel())
        if size <= 0.0:
            continue
        r = float(v.ravel() @ rolled.ravel()) / size
        if r > 0.0 and float(np.abs(v - r * rolled).max()) <= _RADIUS_RTOL * scale:
            return r
    return None


def checked_coefficient(coefficient) -> float:
    """``coefficient`` [m] as a float; InputError (``option="rolling_resistance"``) unless a finite number >= 0."""
    try:
        mu = float(coefficient)
    except (TypeError, ValueError):
        mu = math.nan
    if isinstance(coefficient, bool) or not (math.isfinite(mu) and mu >= 0.0):
        raise InputError(f"rolling_resistance must be a finite number >= 0 in [m] (the resisting torque per newton "
                         f"of load; 1e-4 m is a hard floor's), got {coefficient!r}", option="rolling_resistance")
    return mu


def rolling_resistance_of(system, coefficient, speed_scale: float = SPEED_SCALE) -> RollingResistance | None:
    """The law of ``system`` (a :class:`~shapeplan.model.system.System`) with ``coefficient`` [m] and the
    regularisation ``speed_scale`` [m/s]; None for a coefficient of 0.

    Raises:
        InputError: ``coefficient`` is not a finite number >= 0 below the rolling radius, or is
            not 0 for a robot with no rolling contact (``option="rolling_resistance"``).
    """
    mu = checked_coefficient(coefficient)
    if mu == 0.0:
        return None
    radius = rolling_radius(system.model, system.configuration(np.zeros(system.n)), system.P, system.output_frame)
    if radius is None:
        raise InputError(f"{system.name} has no ball or wheel rolling with its output link '{system.output_link}', so "
                         "it has no rolling resistance: leave rolling_resistance at 0", option="rolling_resistance")
    if mu >= radius:
        raise InputError(f"rolling_resistance {mu:g} m must be less than the rolling radius {radius:g} m "
                         "(1e-4 m is a hard floor's)", option="rolling_resistance")
    scale = float(speed_scale) if not isinstance(speed_scale, bool) else math.nan
    if not (math.isfinite(scale) and scale > 0.0):
        raise InputError(f"the rolling resistance's speed scale must be a finite number > 0 in [m/s], got "
                         f"{speed_scale!r}", option="speed_scale")
    weight = float(pin.computeTotalMass(system.model)) * system.gravity_magnitude
    return RollingResistance(coefficient=mu, radius=radius, normal_force=weight, speed_scale=scale)
