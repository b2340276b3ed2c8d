"""A two-wheeled inverted pendulum (differential drive), derived here by sympy from first principles.

The model never reads a URDF and imports neither Pinocchio nor shapeplan: the kinetic and
potential energies of the three bodies are written from their rigid-body motion, the
Euler-Lagrange expressions follow by differentiation, and the nonholonomic rolling
constraints are imposed by the Lagrange-d'Alembert projection onto the admissible
velocities. It is the independent answer a Pinocchio-based implementation is judged
against (to 1e-10).

Frames and coordinates
----------------------
* World frame: z up, gravity ``(0, 0, -g)``.
* Generalized coordinates ``q = (x, y, psi, theta, phi_L, phi_R)``: ``(x, y)`` [m] the axle
  midpoint on the ground plane (the midpoint itself is at height ``r``), ``psi`` [rad] the
  heading (yaw about world z), ``theta`` [rad] the body pitch about the axle (positive tilts
  the top toward the heading), ``phi_L``, ``phi_R`` [rad] each wheel's angle relative to the
  body about the axle.
* Body frame B: origin at the axle midpoint, orientation ``R_B = Rz(psi) @ Ry(theta)``; the
  axle is the body's +y axis, forward is +x and up is +z at ``theta = 0``. The body's centre of
  mass is at body-frame position ``c = (cx, cy, cz)``, its inertia about that centre in
  body-frame axes is the full symmetric ``I_B``, its mass ``m_b``.
* Wheels: the left centre at body-frame ``(0, +b/2, 0)``, the right at ``(0, -b/2, 0)``; each
  of mass ``m_w`` with its centre of mass at its centre, inertia ``I_a`` about the axle and
  ``I_t`` about any transverse axis, radius ``r``; wheel j's orientation is
  ``R_B @ Ry(phi_j)``.

Constraints and inputs
----------------------
No side slip of the axle midpoint and rolling without slip of each wheel (the contact point
of each wheel, ``r`` below its centre, has zero velocity). The independent velocities are
``nu = (s, omega, thetadot)``: ``s`` [m/s] the forward speed of the axle midpoint along
``(cos psi, sin psi)``, ``omega = psidot`` [rad/s]. Then ``qdot = G(q) nu`` with ::

    xdot = s cos psi,   ydot = s sin psi,   psidot = omega,   thetadot = thetadot,
    phidot_L = (s - omega b / 2) / r - thetadot,   phidot_R = (s + omega b / 2) / r - thetadot.

:func:`_self_check` derives each contact point's velocity from the wheel's rigid-body motion
and confirms that it vanishes on the range of ``G`` and that the constraint Jacobian has
rank 3 (so ``G`` spans all admissible velocities). The motor torques ``tau = (tau_L, tau_R)``
[N m] act between body and wheel, so their virtual power is ``tau_L phidot_L + tau_R phidot_R``
and ``S`` selects the wheel rows. The constrained dynamics read ::

    mass(theta) @ nudot + bias(theta, nu) = input_matrix(theta) @ tau,

with ``mass = G^T M G``, ``bias = G^T (M Gdot nu + C(q, qdot) qdot + grad V)`` at ``qdot = G nu``,
``input_matrix = G^T S``; none depends on ``x, y, psi, phi_L, phi_R``: the projected entries,
reduced modulo ``sin^2 + cos^2 = 1``, contain none of them (and :func:`_self_check` evaluates
the projection before that reduction at random points).

Yaw-pitch coupling, and the textbook model it reduces to
--------------------------------------------------------
Yaw and pitch are coupled in three ways: the yaw inertia ``M22`` depends on the pitch (a
tilted body presents a different inertia about the vertical); turning produces an
``omega^2`` term in the pitch row (the centrifugal and gyroscopic moment that pitches a
turning body) and one in the forward row (the centripetal force on the offset COM); and the
yaw row carries ``thetadot omega`` and ``s omega`` Coriolis terms. For the symmetric
case (``cx = cy = 0``, ``l = cz``, ``I_B = diag(I1, I2, I3)``) the derivation yields the model of
Kim & Kwon (2015), "Dynamic modeling and control of a two-wheeled inverted pendulum"
(Pathak, Franch & Agrawal 2005 have the same structure) ::

    M11 = m_b + 2 m_w + 2 I_a / r^2                                   [kg]
    M13 = m_b l cos(theta)                                            [kg m]
    M22 = I3 + 2 I_t + (m_w + I_a / r^2) b^2 / 2 - (I3 - I1 - m_b l^2) sin(theta)^2    [kg m^2]
    M33 = I2 + m_b l^2                                                [kg m^2]
    M12 = M23 = 0
    h1  = -m_b l sin(theta) (thetadot^2 + omega^2)                    [N]
    h2  = 2 (m_b l^2 + I1 - I3) sin(theta) cos(theta) thetadot omega + m_b l sin(theta) s omega   [N m]
    h3  = (I3 - I1 - m_b l^2) sin(theta) cos(theta) omega^2 - m_b g l sin(theta)                 [N m]
    input_matrix = [[1/r, 1/r], [-b/(2r), b/(2r)], [-1, -1]]

:func:`symmetric_closed_form` evaluates these hand-written formulas; :func:`_self_check`
confirms that they match the Lagrange-d'Alembert result to 1e-12 for a symmetric parameter
set, and symbolically that the general result is power-consistent (with ``tau = 0``,
``nu^T bias = thetadot dV/dtheta + nu^T (d mass / dt) nu / 2``: ideal constraints do no work)
and that ``mass`` is the Hessian of the constrained kinetic energy ``T(q, G nu)``.

The symbolic derivation runs once per process, on first use, with the parameters as symbols
(about 3 s); every :class:`TwipModel` binds its numbers to the same compiled callables.
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np
import sympy as sp

__all__ = ["COORDINATES", "GENERAL_EXAMPLE", "SYMMETRIC_EXAMPLE", "TwipModel", "TwipParameters",
           "VELOCITIES", "symmetric_closed_form"]

#: Names of the generalized coordinates, in the order of ``q``.
COORDINATES = ("x", "y", "psi", "theta", "phi_L", "phi_R")
#: Names of the independent velocities, in the order of ``nu``.
VELOCITIES = ("s", "omega", "thetadot")


@dataclass(frozen=True)
class TwipParameters:
    """Physical parameters of the two-wheeled inverted pendulum (frames in the module docstring).

    Attributes:
        m_b: body mass [kg].
        c: body centre of mass in the body frame, ``(cx, cy, cz)`` [m], relative to the axle
            midpoint.
        I_B: body inertia about its centre of mass in body-frame axes, a symmetric 3x3 nested
            tuple [kg m^2] (products of inertia allowed).
        m_w: mass of one wheel [kg].
        I_a: inertia of one wheel about the axle [kg m^2].
        I_t: inertia of one wheel about a transverse axis through its centre [kg m^2].
        r: wheel radius [m].
        b: track width, the distance between the wheel centres [m].
        g: gravitational acceleration [m/s^2].
    """

    m_b: float
    c: tuple[float, float, float]
    I_B: tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]
    m_w: float
    I_a: float
    I_t: float
    r: float
    b: float
    g: float = 9.81

    def __post_init__(self):
        inertia = np.asarray(self.I_B, dtype=float)
        if np.shape(self.c) != (3,) or inertia.shape != (3, 3):
            raise ValueError(f"c must have shape (3,) and I_B shape (3, 3); got {np.shape(self.c)} "
                             f"and {inertia.shape}")
        values = np.r_[self.m_b, self.c, inertia.ravel(), self.m_w, self.I_a, self.I_t, self.r,
                       self.b, self.g]
        if not np.all(np.isfinite(values)):
            raise ValueError("TwipParameters must be finite")
        if not np.allclose(inertia, inertia.T, rtol=0.0, atol=1e-12 * np.abs(inertia).max()):
            raise ValueError(f"I_B must be symmetric; got {self.I_B}")
        for name in ("m_b", "m_w", "r", "b"):
            if getattr(self, name) <= 0.0:
                raise ValueError(f"{name} must be positive; got {getattr(self, name)}")
        for name in ("I_a", "I_t"):
            if getattr(self, name) < 0.0:
                raise ValueError(f"{name} must be non-negative; got {getattr(self, name)}")

    @property
    def is_symmetric(self) -> bool:
        """True when ``cx = cy = 0`` and ``I_B`` is diagonal (the textbook case)."""
        inertia = np.asarray(self.I_B, dtype=float)
        return self.c[0] == 0.0 and self.c[1] == 0.0 and np.all(inertia == np.diag(np.diag(inertia)))

    def values(self) -> tuple[float, ...]:
        """The 16 numbers in the order of the derivation's parameter symbols."""
        (ixx, ixy, ixz), (_, iyy, iyz), (_, _, izz) = np.asarray(self.I_B, dtype=float)
        return (self.m_b, *map(float, self.c), ixx, iyy, izz, ixy, ixz, iyz, self.m_w, self.I_a,
                self.I_t, self.r, self.b, self.g)


def _rz(a):
    return sp.Matrix([[sp.cos(a), -sp.sin(a), 0], [sp.sin(a), sp.cos(a), 0], [0, 0, 1]])


def _ry(a):
    return sp.Matrix([[sp.cos(a), 0, sp.sin(a)], [0, 1, 0], [-sp.sin(a), 0, sp.cos(a)]])


def _time_derivative(expr, q, dq):
    """d/dt of an expression of ``q`` along ``qdot = dq`` (chain rule)."""
    return sum((sp.diff(expr, qi) * dqi for qi, dqi in zip(q, dq)), sp.zeros(*expr.shape))


def _trig_normal_form(matrix, angles):
    """Each entry reduced modulo ``cos(a)^2 + sin(a)^2 = 1`` for every angle in ``angles``.

    The sines and cosines become polynomial variables and each entry is divided by the
    polynomials ``c_a^2 + s_a^2 - 1`` (a Groebner basis: their leading terms are coprime), so
    the remainder is a unique normal form and an identity reduces to exactly zero. Much
    faster than ``trigsimp`` on these products of rotations.
    """
    cos_sin = [sp.symbols(f"c_{a} s_{a}", real=True) for a in angles]
    to_poly = {}
    for a, (ca, sa) in zip(angles, cos_sin):
        to_poly.update({sp.cos(a): ca, sp.sin(a): sa})
    back = {v: k for k, v in to_poly.items()}
    basis = [ca**2 + sa**2 - 1 for ca, sa in cos_sin]
    # lex order with each cosine ahead of its sine: c^2 is the leading term, rewritten 1 - s^2
    gens = [v for ca, sa in cos_sin for v in (ca, sa)]

    def reduce(entry):
        entry = sp.expand(entry.xreplace(to_poly))
        if entry == 0:
            return entry
        _, remainder = sp.reduced(entry, basis, *gens, order="lex")
        return remainder.xreplace(back)

    return matrix.applyfunc(reduce)


def _body_angular_velocity(rotation, q, dq):
    """Angular velocity in body axes, the vee of ``R^T Rdot``; also returns the residual of its
    skew-symmetry (a 3x3 matrix that must reduce to zero)."""
    angles = [a for a in q if rotation.has(a)]
    skew = _trig_normal_form(rotation.T * _time_derivative(rotation, q, dq), angles)
    omega = sp.Matrix([skew[2, 1], skew[0, 2], skew[1, 0]])
    return omega, _trig_normal_form(skew + skew.T, angles)


@dataclass(frozen=True)
class _Derivation:
    """The symbolic model, parameters as symbols (module docstring for the conventions)."""

    q: tuple  # 6 coordinate symbols
    dq: tuple  # 6 velocity symbols
    nu: tuple  # 3 independent velocity symbols
    params: tuple  # 16 parameter symbols, in TwipParameters.values() order
    kinetic: sp.Expr  # T(q, dq) [J]
    potential: sp.Expr  # V(q) [J]
    full_mass: sp.Matrix  # (6, 6)
    full_bias: sp.Matrix  # (6, 1): C(q, dq) dq + grad V
    G: sp.Matrix  # (6, 3)
    S: sp.Matrix  # (6, 2)
    mass_at_q: sp.Matrix  # (3, 3), G^T M G, as projected at general q
    bias_at_q: sp.Matrix  # (3, 1), G^T (M Gdot nu + C qdot + grad V), general q, qdot = G nu
    mass: sp.Matrix  # (3, 3), mass_at_q in trigonometric normal form: a function of theta only
    bias: sp.Matrix  # (3, 1), bias_at_q in normal form: a function of theta and nu only
    potential_theta: sp.Expr  # V as a function of theta [J]
    input_matrix: sp.Matrix  # (3, 2), G^T S
    contact_velocity: sp.Matrix  # (6, 1): left then right contact point velocity, world axes, at dq
    rotation_residuals: sp.Matrix  # stacked R^T Rdot + (R^T Rdot)^T of the three bodies
    seconds: float  # time the derivation took [s]


@functools.lru_cache(maxsize=None)
def _derive() -> _Derivation:
    start = time.perf_counter()
    q = sp.symbols("x y psi theta phi_L phi_R", real=True)
    dq = sp.symbols("xd yd psid thetad phid_L phid_R", real=True)
    nu = sp.symbols("s omega thetad_nu", real=True)
    params = sp.symbols("m_b cx cy cz Ixx Iyy Izz Ixy Ixz Iyz m_w I_a I_t r b g", real=True)
    m_b, cx, cy, cz, ixx, iyy, izz, ixy, ixz, iyz, m_w, i_a, i_t, r, b, g = params
    x, y, psi, theta, phi_l, phi_r = q
    dqv = sp.Matrix(dq)

    rot_b = _rz(psi) * _ry(theta)
    origin = sp.Matrix([x, y, r])
    inertia_b = sp.Matrix([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    inertia_w = sp.diag(i_t, i_a, i_t)

    # body: translation of its centre of mass, rotation in body axes
    com_b = origin + rot_b * sp.Matrix([cx, cy, cz])
    v_b = com_b.jacobian(q) * dqv
    w_b, res_b = _body_angular_velocity(rot_b, q, dq)
    kinetic = (m_b * v_b.dot(v_b) + (w_b.T * inertia_b * w_b)[0, 0]) / 2
    potential = m_b * g * com_b[2]

    contact = []
    residuals = [res_b]
    for side, phi in ((1, phi_l), (-1, phi_r)):
        rot_w = rot_b * _ry(phi)
        centre = origin + rot_b * sp.Matrix([0, side * b / 2, 0])
        v_w = centre.jacobian(q) * dqv
        w_w, res_w = _body_angular_velocity(rot_w, q, dq)
        residuals.append(res_w)
        kinetic += (m_w * v_w.dot(v_w) + (w_w.T * inertia_w * w_w)[0, 0]) / 2
        potential += m_w * g * centre[2]
        # velocity of the wheel's material point at the contact, r below the centre
        contact.append(v_w + (rot_w * w_w).cross(sp.Matrix([0, 0, -r])))

    full_mass = sp.hessian(kinetic, dq)
    momentum = sp.Matrix([kinetic]).jacobian(dq).T
    full_bias = (momentum.jacobian(q) * dqv - sp.Matrix([kinetic]).jacobian(q).T
                 + sp.Matrix([potential]).jacobian(q).T)

    s, omega, thetad = nu
    G = sp.Matrix([
        [sp.cos(psi), 0, 0],
        [sp.sin(psi), 0, 0],
        [0, 1, 0],
        [0, 0, 1],
        [1 / r, -b / (2 * r), -1],
        [1 / r, b / (2 * r), -1],
    ])
    S = sp.Matrix([[0, 0], [0, 0], [0, 0], [0, 0], [1, 0], [0, 1]])
    nuv = sp.Matrix(nu)
    qdot = G * nuv
    on_constraint = dict(zip(dq, qdot))
    gdot = _time_derivative(G, q, qdot)
    mass_at_q = G.T * full_mass * G
    bias_at_q = G.T * (full_mass.subs(on_constraint) * gdot * nuv + full_bias.subs(on_constraint))
    # the normal form is unique, so a reduced entry free of x, y, psi, phi is independent of them
    mass = _trig_normal_form(mass_at_q, q[2:])
    bias = _trig_normal_form(bias_at_q, q[2:])
    potential_theta = _trig_normal_form(sp.Matrix([potential]), q[2:])[0]
    leftover = (mass.free_symbols | bias.free_symbols | potential_theta.free_symbols) & set(q) - {theta}
    if leftover:
        raise AssertionError(f"the reduced model depends on {sorted(map(str, leftover))}")
    return _Derivation(
        q=q, dq=dq, nu=nu, params=params, kinetic=kinetic, potential=potential,
        full_mass=full_mass, full_bias=full_bias, G=G, S=S, mass_at_q=mass_at_q,
        bias_at_q=bias_at_q, mass=mass, bias=bias, potential_theta=potential_theta,
        input_matrix=G.T * S, contact_velocity=sp.Matrix.vstack(*contact),
        rotation_residuals=sp.Matrix.vstack(*residuals), seconds=time.perf_counter() - start)


@dataclass(frozen=True)
class _Compiled:
    """Numeric callables of the derivation; the last 16 arguments are the parameters."""

    mass: Callable  # (theta, *params) -> (3, 3)
    bias: Callable  # (theta, s, omega, thetadot, *params) -> (3, 1)
    input_matrix: Callable  # (*params) -> (3, 2)
    full_mass: Callable  # (*q, *params) -> (6, 6)
    G: Callable  # (*q, *params) -> (6, 3)
    mass_at_q: Callable  # (*q, *params) -> (3, 3), as projected, before the normal form
    bias_at_q: Callable  # (*q, *nu, *params) -> (3, 1)
    potential: Callable  # (theta, *params) -> scalar [J]
    seconds: float  # derivation plus compilation time [s]


@functools.lru_cache(maxsize=None)
def _compiled() -> _Compiled:
    start = time.perf_counter()
    d = _derive()
    theta = d.q[3]

    def compile_(args, expr):
        return sp.lambdify(args, expr, modules="numpy", cse=True)

    return _Compiled(
        mass=compile_((theta, *d.params), d.mass),
        bias=compile_((theta, *d.nu, *d.params), d.bias),
        input_matrix=compile_(d.params, d.input_matrix),
        full_mass=compile_((*d.q, *d.params), d.full_mass),
        G=compile_((*d.q, *d.params), d.G),
        mass_at_q=compile_((*d.q, *d.params), d.mass_at_q),
        bias_at_q=compile_((*d.q, *d.nu, *d.params), d.bias_at_q),
        potential=compile_((theta, *d.params), d.potential_theta),
        seconds=d.seconds + time.perf_counter() - start,
    )


def _array(value, shape) -> np.ndarray:
    return np.broadcast_to(np.asarray(value, dtype=float), shape).copy()


class TwipModel:
    """Numeric constrained dynamics ``mass(theta) nudot + bias(theta, nu) = input_matrix(theta) tau``.

    Args:
        p: the physical parameters.

    Coordinates, units and conventions are the module docstring's. The symbolic derivation is
    shared by every instance and built on the first instance's creation.
    """

    def __init__(self, p: TwipParameters):
        self.parameters = p
        self._p = p.values()
        self._fn = _compiled()

    def mass(self, theta: float) -> np.ndarray:
        """Reduced inertia ``G^T M G``, shape (3, 3), rows and columns in ``nu`` order: [kg] for
        ``(s, s)``, [kg m] for ``(s, omega)`` and ``(s, thetadot)``, [kg m^2] otherwise; ``theta`` [rad]."""
        return _array(self._fn.mass(float(theta), *self._p), (3, 3))

    def bias(self, theta: float, nu) -> np.ndarray:
        """Reduced bias ``G^T (M Gdot nu + C qdot + grad V)`` at ``qdot = G nu``, shape (3,):
        [N], [N m], [N m]. ``theta`` [rad]; ``nu = (s, omega, thetadot)`` in [m/s, rad/s, rad/s]."""
        s, omega, thetad = np.asarray(nu, dtype=float).reshape(3)
        return _array(self._fn.bias(float(theta), s, omega, thetad, *self._p), (3, 1))[:, 0]

    def input_matrix(self, theta: float) -> np.ndarray:
        """``G^T S``, shape (3, 2), columns ``(tau_L, tau_R)`` in [N m]; rows in [1/m], [1], [1].
        It does not depend on ``theta`` [rad], which is accepted for a uniform signature."""
        return _array(self._fn.input_matrix(*self._p), (3, 2))

    def full_mass(self, q) -> np.ndarray:
        """Unconstrained inertia ``M(q)`` of the six coordinates, shape (6, 6); ``q`` shape (6,)."""
        return _array(self._fn.full_mass(*np.asarray(q, dtype=float).reshape(6), *self._p), (6, 6))

    def G(self, q) -> np.ndarray:
        """Admissible velocities ``qdot = G(q) nu``, shape (6, 3); ``q`` shape (6,)."""
        return _array(self._fn.G(*np.asarray(q, dtype=float).reshape(6), *self._p), (6, 3))

    def acceleration(self, theta: float, nu, tau) -> np.ndarray:
        """``nudot`` [m/s^2, rad/s^2, rad/s^2], shape (3,), for torques ``tau`` (2,) [N m]."""
        rhs = self.input_matrix(theta) @ np.asarray(tau, dtype=float).reshape(2) - self.bias(theta, nu)
        return np.linalg.solve(self.mass(theta), rhs)

    def energy(self, theta: float, nu) -> float:
        """Total energy ``nu^T mass nu / 2 + V`` [J], heights measured from the axle (so
        ``V = m_b g (cz cos theta - cx sin theta)``); ``theta`` [rad], ``nu`` shape (3,)."""
        nu = np.asarray(nu, dtype=float).reshape(3)
        return float(nu @ self.mass(theta) @ nu / 2 + self.potential(theta))

    def potential(self, theta: float) -> float:
        """Potential energy ``V`` [J], zero with the body's centre of mass at axle height;
        ``theta`` [rad]."""
        p = self.parameters
        return float(self._fn.potential(float(theta), *self._p)) - (p.m_b + 2 * p.m_w) * p.g * p.r


def symmetric_closed_form(p: TwipParameters, theta: float, nu) -> tuple[np.ndarray, np.ndarray]:
    """The textbook reduced model (module docstring) for a symmetric body.

    Args:
        p: parameters with ``cx = cy = 0`` and a diagonal ``I_B``.
        theta: pitch [rad].
        nu: ``(s, omega, thetadot)`` [m/s, rad/s, rad/s], shape (3,).

    Returns:
        ``(mass, bias)`` of shapes (3, 3) and (3,), as :meth:`TwipModel.mass` and
        :meth:`TwipModel.bias`.

    Raises:
        ValueError: if the body is not symmetric (the formulas would silently be wrong).
    """
    if not p.is_symmetric:
        raise ValueError(f"symmetric_closed_form needs cx = cy = 0 and a diagonal I_B; got c = {p.c}, "
                         f"I_B = {p.I_B}. Use TwipModel for the general body.")
    s, omega, thetad = np.asarray(nu, dtype=float).reshape(3)
    i1, i2, i3 = np.diag(np.asarray(p.I_B, dtype=float))
    l, m_b = p.c[2], p.m_b
    sn, cs = np.sin(theta), np.cos(theta)
    tilt = i3 - i1 - m_b * l**2  # the pitch-dependent part of the yaw inertia, per sin^2
    m11 = m_b + 2 * p.m_w + 2 * p.I_a / p.r**2
    m13 = m_b * l * cs
    m22 = i3 + 2 * p.I_t + (p.m_w + p.I_a / p.r**2) * p.b**2 / 2 - tilt * sn**2
    m33 = i2 + m_b * l**2
    mass = np.array([[m11, 0.0, m13], [0.0, m22, 0.0], [m13, 0.0, m33]])
    bias = np.array([
        -m_b * l * sn * (thetad**2 + omega**2),
        -2 * tilt * sn * cs * thetad * omega + m_b * l * sn * s * omega,
        tilt * sn * cs * omega**2 - m_b * p.g * l * sn,
    ])
    return mass, bias


def _max_relative(actual, expected) -> float:
    """``max|actual - expected| / max(1, max|expected|)``."""
    actual, expected = np.asarray(actual, dtype=float), np.asarray(expected, dtype=float)
    return float(np.abs(actual - expected).max() / max(1.0, np.abs(expected).max()))


def _require(error: float, tol: float, what: str) -> None:
    if not error <= tol:
        raise AssertionError(f"{what}: error {error:.3e} above {tol:.0e}")


#: A symmetric body (the textbook case) and a general one (offset COM, products of inertia).
SYMMETRIC_EXAMPLE = TwipParameters(
    m_b=10.0, c=(0.0, 0.0, 0.3), I_B=((0.4, 0.0, 0.0), (0.0, 0.35, 0.0), (0.0, 0.0, 0.12)),
    m_w=1.0, I_a=0.005, I_t=0.0026, r=0.1, b=0.4)
GENERAL_EXAMPLE = TwipParameters(
    m_b=9.0, c=(0.03, -0.02, 0.28), I_B=((0.42, 0.011, -0.02), (0.011, 0.37, 0.015), (-0.02, 0.015, 0.13)),
    m_w=1.1, I_a=0.0055, I_t=0.003, r=0.105, b=0.42, g=9.80665)


def _self_check(n: int = 25, seed: int = 0) -> dict[str, float]:
    """Check the derivation; returns each check's largest error and raises AssertionError on one
    above its tolerance. Symbolic checks count the entries that fail to reduce to zero.

    * ``rotation``: ``R^T Rdot`` of each body is exactly skew-symmetric (symbolic, 0 entries).
    * ``contact``: each wheel's contact-point velocity, from its rigid-body motion, is zero at
      ``qdot = G nu`` (symbolic, 0 entries); the constraint Jacobian ``A = d(contact)/d(qdot)``
      has rank 3 at random ``q`` (reported as ``3 - rank``), so ``G`` spans every admissible
      velocity.
    * ``independence``: the reduced entries are free of ``x, y, psi, phi`` (symbolic, checked by
      :func:`_derive`), and the projection ``G^T M G``, ``G^T (...)`` evaluated before the
      normal form at random ``(x, y, psi, phi)`` equals the public callables (relative, 1e-12).
    * ``hessian``: ``mass`` is the Hessian in ``nu`` of ``T(q, G nu)`` (symbolic, 0 entries).
    * ``power``: with ``tau = 0``, ``nu^T bias = thetadot dV/dtheta + thetadot nu^T (dmass/dtheta) nu / 2``,
      i.e. the ideal constraints do no work and energy is conserved (symbolic, 0 entries).
    * ``closed_form``: :func:`symmetric_closed_form` against the derivation, symmetric body, at
      random states (relative, 1e-12).
    * ``spd``: the full and reduced inertias are symmetric and positive definite at random
      states; reported is the largest ``-lambda_min / lambda_max`` (must be negative).
    """
    d = _derive()
    rng = np.random.default_rng(seed)
    errors: dict[str, float] = {}
    angles = d.q[2:]
    theta, thetad = d.q[3], d.nu[2]
    nuv = sp.Matrix(d.nu)

    errors["rotation"] = float(sum(e != 0 for e in d.rotation_residuals))
    _require(errors["rotation"], 0.0, "R^T Rdot is not skew-symmetric")

    on_g = dict(zip(d.dq, d.G * nuv))
    contact = _trig_normal_form(d.contact_velocity.subs(on_g), angles)
    errors["contact"] = float(sum(e != 0 for e in contact))
    jac = d.contact_velocity.jacobian(d.dq)
    if jac.has(*d.dq):
        raise AssertionError("the contact velocity is not linear in qdot")
    jac_fn = sp.lambdify((*d.q, *d.params), jac, modules="numpy")
    for _ in range(n):
        jac_num = np.asarray(jac_fn(*rng.uniform(-np.pi, np.pi, 6), *GENERAL_EXAMPLE.values()), dtype=float)
        errors["contact"] = max(errors["contact"], float(3 - np.linalg.matrix_rank(jac_num, tol=1e-10)))
    _require(errors["contact"], 0.0, "a contact point moves at qdot = G nu, or A has not rank 3")

    hess = (sp.hessian(d.kinetic.subs(on_g), d.nu) - d.mass_at_q).applyfunc(sp.expand)
    errors["hessian"] = float(sum(e != 0 for e in hess))
    _require(errors["hessian"], 0.0, "G^T M G is not the Hessian of T(q, G nu)")

    power = ((nuv.T * d.bias)[0] - thetad * sp.diff(d.potential_theta, theta)
             - thetad * (nuv.T * sp.diff(d.mass, theta) * nuv)[0] / 2)
    errors["power"] = float(_trig_normal_form(sp.Matrix([power]), angles)[0] != 0)
    _require(errors["power"], 0.0, "the unforced constrained motion does not conserve energy")

    fn = _compiled()
    errors.update(independence=0.0, closed_form=0.0, spd=-np.inf)
    for params in (SYMMETRIC_EXAMPLE, GENERAL_EXAMPLE):
        model = TwipModel(params)
        for _ in range(n):
            q = np.r_[rng.uniform(-5.0, 5.0, 2), rng.uniform(-np.pi, np.pi, 4)]
            nu = rng.uniform(-2.0, 2.0, 3)
            mass, bias = model.mass(q[3]), model.bias(q[3], nu)
            errors["independence"] = max(
                errors["independence"],
                _max_relative(fn.mass_at_q(*q, *model._p), mass),
                _max_relative(np.asarray(fn.bias_at_q(*q, *nu, *model._p))[:, 0], bias))
            if params.is_symmetric:
                mass_cf, bias_cf = symmetric_closed_form(params, q[3], nu)
                errors["closed_form"] = max(errors["closed_form"], _max_relative(mass, mass_cf),
                                            _max_relative(bias, bias_cf))
            for matrix in (model.full_mass(q), mass):
                if not np.array_equal(matrix, matrix.T):
                    raise AssertionError("an inertia matrix is not symmetric")
                eig = np.linalg.eigvalsh(matrix)
                errors["spd"] = max(errors["spd"], -eig[0] / eig[-1])
    _require(errors["independence"], 1e-12, "the reduced model depends on x, y, psi or phi")
    _require(errors["closed_form"], 1e-12, "textbook formulas and derivation disagree")
    _require(errors["spd"], -np.finfo(float).tiny, "an inertia matrix is not positive definite")
    return errors


if __name__ == "__main__":
    start = time.perf_counter()
    result = _self_check()
    print(f"derivation and compilation {_compiled().seconds:.2f} s, checks {time.perf_counter() - start:.2f} s")
    for name, value in result.items():
        print(f"{name:>12}: {value:.3e}")
