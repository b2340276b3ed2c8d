"""Dynamics of the planar bundled robots against Lagrangians derived here, by sympy.

The Lagrangians below do not look at the URDF: the physical parameters are constants
written in this file (the numbers the URDFs and robots/README.md state), the kinematics
are written out by hand, and the Euler-Lagrange equations are derived symbolically. So
every comparison is a cross-check of the whole chain URDF -> Pinocchio -> couplings ->
actuation -> change of coordinates in :class:`shapeplan.System`.

Sign conventions (robots/README.md): the pole/body angle is measured from upright and a
positive angle tilts the top toward +x, so the potential is ``m g l cos(angle)`` plus a
constant.

Tolerances: matrices and vectors agree to ``RTOL = 1e-10`` relative to the largest
magnitude of the expected array over the batch (``atol = RTOL * max|expected|``); the
energy drift over 3 s of zero-input motion, relative to the largest kinetic energy
reached, is below ``DRIFT_TOL = 1e-7``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Callable

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

import shapeplan

RTOL = 1e-10
DRIFT_TOL = 1e-7
#: Gravity [m/s^2]: Pinocchio's default (Barto et al. 1983 used 9.8).
G_ACC = 9.81
N_STATES = 64

# cartpole: Barto, Sutton & Anderson 1983 (robots/README.md)
CART_MASS = 1.0  # [kg]
POLE_MASS = 0.1  # [kg]
POLE_LENGTH = 1.0  # [m], uniform rod, hinge at one end
POLE_HALF = 0.5 * POLE_LENGTH  # [m], hinge to COM
POLE_INERTIA = POLE_MASS * POLE_LENGTH**2 / 12.0  # [kg m^2], about the COM, across the rod
CART_HEIGHT = 0.05  # [m], cart frame above the track (a constant in the potential only)
HINGE_HEIGHT = 0.05  # [m], hinge above the cart frame

# wheeled_pendulum: representative values, inertias from the geometry (robots/README.md)
WHEEL_RADIUS = 0.08  # [m]
WHEEL_MASS = 2 * 0.5  # [kg], two solid discs lumped
WHEEL_INERTIA = 2 * 0.5 * 0.5 * WHEEL_RADIUS**2  # [kg m^2], about the axle, two discs m r^2 / 2
BODY_MASS = 6.0  # [kg]
BODY_COM = 0.30  # [m], axle to body COM
BODY_DEPTH, BODY_HEIGHT = 0.12, 0.50  # [m], box extent along x and z
BODY_INERTIA = BODY_MASS * (BODY_DEPTH**2 + BODY_HEIGHT**2) / 12.0  # [kg m^2], about y at the COM

ROBOTS = ("cartpole", "wheeled_pendulum")


@dataclass(frozen=True)
class Lagrangian:
    """Equations of motion M(q) q'' + h(q, q') = F tau of a planar robot, in the decoupled
    coordinates q = (q_x, q_s); every function is batched over states of shape (N, 2)."""

    mass_matrix: Callable[[np.ndarray], np.ndarray]  # (N, 2) -> (N, 2, 2) [kg m^2 or kg]
    bias: Callable[[np.ndarray, np.ndarray], np.ndarray]  # -> (N, 2), C q' + G
    gravity: Callable[[np.ndarray], np.ndarray]  # -> (N, 2)
    kinetic: Callable[[np.ndarray, np.ndarray], np.ndarray]  # -> (N,) [J]
    potential: Callable[[np.ndarray], np.ndarray]  # -> (N,) [J]
    output: Callable[[np.ndarray], np.ndarray]  # -> (N, 1) [m]
    actuation: np.ndarray  # (2, 1)


def _batched(expr, args):
    """Lambdify a sympy scalar or matrix into a function of (N,) arrays, one per symbol in
    ``args``, returning (N,) or (N, rows, cols)."""
    scalar = isinstance(expr, sp.Expr)
    matrix = sp.Matrix([expr]) if scalar else sp.Matrix(expr)
    # entry by entry: a constant entry comes back from lambdify as a scalar
    entries = [[sp.lambdify(args, e, modules="numpy") for e in row] for row in matrix.tolist()]

    def evaluate(*arrays):
        n = np.shape(arrays[0])[0]
        out = np.empty((n, *matrix.shape))
        for i, row in enumerate(entries):
            for j, fn in enumerate(row):
                out[:, i, j] = np.broadcast_to(np.asarray(fn(*arrays), dtype=float), (n,))
        return out[:, 0, 0] if scalar else out

    return evaluate


def _euler_lagrange(kinetic, potential, power, q, dq, tau, output) -> Lagrangian:
    """M = d2T/dq'2, h = (d/dq dT/dq') q' - dT/dq + dV/dq, F = d2(power)/dq' dtau."""
    dqv = sp.Matrix(dq)
    mass = sp.hessian(kinetic, dq)
    momentum = sp.Matrix([kinetic]).jacobian(dq).T
    grav = sp.Matrix([potential]).jacobian(q).T
    bias = momentum.jacobian(q) * dqv - sp.Matrix([kinetic]).jacobian(q).T + grav
    forcing = sp.Matrix([power]).jacobian(dq).T.jacobian([tau])
    assert not forcing.free_symbols, "the actuation must be constant"

    args = list(q) + list(dq)
    mass_fn = _batched(mass, list(q))
    bias_fn = _batched(bias, args)
    grav_fn = _batched(grav, list(q))
    kin_fn = _batched(sp.simplify(kinetic), args)
    pot_fn = _batched(potential, list(q))
    out_fn = _batched(sp.Matrix([output]), list(q))
    return Lagrangian(
        mass_matrix=lambda Q: mass_fn(*Q.T),
        bias=lambda Q, dQ: bias_fn(*Q.T, *dQ.T)[:, :, 0],
        gravity=lambda Q: grav_fn(*Q.T)[:, :, 0],
        kinetic=lambda Q, dQ: kin_fn(*Q.T, *dQ.T),
        potential=lambda Q: pot_fn(*Q.T),
        output=lambda Q: out_fn(*Q.T)[:, :, 0],
        actuation=np.array(forcing.tolist(), dtype=float),
    )


def _cartpole() -> Lagrangian:
    """Cart x, pole angle th from upright; q_x = x, q_s = th (F = [1; 0] already)."""
    x, th, dx, dth, tau = sp.symbols("x th dx dth tau", real=True)
    pole_com = sp.Matrix([x + POLE_HALF * sp.sin(th), CART_HEIGHT + HINGE_HEIGHT + POLE_HALF * sp.cos(th)])
    pole_vel = pole_com.jacobian([x, th]) * sp.Matrix([dx, dth])
    kinetic = (
        CART_MASS * dx**2 / 2
        + POLE_MASS * (pole_vel.T * pole_vel)[0] / 2
        + POLE_INERTIA * dth**2 / 2
    )
    potential = CART_MASS * G_ACC * CART_HEIGHT + POLE_MASS * G_ACC * pole_com[1]
    power = tau * dx  # the force pushes the cart
    return _euler_lagrange(kinetic, potential, power, [x, th], [dx, dth], tau, output=x)


def _wheeled_pendulum() -> Lagrangian:
    """Derived in (x, phi) with the wheel angle x / r_w (rolling), then changed to
    q_x = x / r_w - phi (the motor angle), q_s = phi: x = r_w (q_x + q_s)."""
    x, phi, dx, dphi, tau = sp.symbols("x phi dx dphi tau", real=True)
    wheel_angle_rate = dx / WHEEL_RADIUS  # rolling without slip
    body_com = sp.Matrix([x + BODY_COM * sp.sin(phi), WHEEL_RADIUS + BODY_COM * sp.cos(phi)])
    body_vel = body_com.jacobian([x, phi]) * sp.Matrix([dx, dphi])
    kinetic = (
        WHEEL_MASS * dx**2 / 2
        + WHEEL_INERTIA * wheel_angle_rate**2 / 2
        + BODY_MASS * (body_vel.T * body_vel)[0] / 2
        + BODY_INERTIA * dphi**2 / 2
    )
    potential = WHEEL_MASS * G_ACC * WHEEL_RADIUS + BODY_MASS * G_ACC * body_com[1]
    power = tau * (wheel_angle_rate - dphi)  # motor between wheel and body

    qx, qs, dqx, dqs = sp.symbols("q_x q_s dq_x dq_s", real=True)
    change = {x: WHEEL_RADIUS * (qx + qs), phi: qs, dx: WHEEL_RADIUS * (dqx + dqs), dphi: dqs}
    return _euler_lagrange(
        kinetic.subs(change),
        potential.subs(change),
        sp.expand(power.subs(change)),
        [qx, qs],
        [dqx, dqs],
        tau,
        output=WHEEL_RADIUS * (qx + qs),
    )


@functools.cache
def lagrangian(name: str) -> Lagrangian:
    return {"cartpole": _cartpole, "wheeled_pendulum": _wheeled_pendulum}[name]()


@functools.cache
def _system(name: str):
    return shapeplan.load(name)


def _states(seed: int, n: int = N_STATES) -> tuple[np.ndarray, np.ndarray]:
    """Random states: q_x in [-5, 5], q_s in [-1.2, 1.2] rad, rates in [-2, 2] per s."""
    rng = np.random.default_rng(seed)
    q = np.column_stack([rng.uniform(-5.0, 5.0, n), rng.uniform(-1.2, 1.2, n)])
    dq = rng.uniform(-2.0, 2.0, (n, 2))
    return q, dq


def assert_close(actual, expected, rtol: float = RTOL):
    """Equal shapes, and equal values to rtol relative to the largest expected magnitude."""
    actual, expected = np.asarray(actual), np.asarray(expected)
    assert actual.shape == expected.shape
    scale = max(float(np.max(np.abs(expected))), np.finfo(float).tiny)
    np.testing.assert_allclose(actual, expected, rtol=0.0, atol=rtol * scale)


# --- the tests --------------------------------------------------------------------------


@pytest.mark.parametrize("name", ROBOTS)
def test_dimensions_and_actuation(name):
    system = _system(name)
    assert (system.n, system.m) == (2, 1)
    np.testing.assert_array_equal(lagrangian(name).actuation, [[1.0], [0.0]])
    assert_close(system.actuation, lagrangian(name).actuation)


@pytest.mark.parametrize("name", ROBOTS)
def test_single_state_is_batched(name):
    system = _system(name)
    q, dq = _states(1, n=1)
    assert system.mass_matrix(q[0]).shape == (1, 2, 2)
    assert system.bias(q[0], dq[0]).shape == (1, 2)
    assert system.forward_dynamics(q[0], dq[0], np.zeros(1)).shape == (1, 2)
    assert system.energy(q[0], dq[0]).shape == (1,)
    assert system.output(q[0]).shape == (1, 1)


@pytest.mark.parametrize("name", ROBOTS)
def test_mass_matrix_matches_lagrangian(name):
    q, _ = _states(10)
    assert_close(_system(name).mass_matrix(q), lagrangian(name).mass_matrix(q))


@pytest.mark.parametrize("name", ROBOTS)
def test_bias_matches_lagrangian(name):
    q, dq = _states(11)
    assert_close(_system(name).bias(q, dq), lagrangian(name).bias(q, dq))


@pytest.mark.parametrize("name", ROBOTS)
def test_gravity_matches_lagrangian(name):
    q, _ = _states(12)
    assert_close(_system(name).gravity(q), lagrangian(name).gravity(q))


@pytest.mark.parametrize("name", ROBOTS)
def test_inverse_dynamics_matches_lagrangian(name):
    q, dq = _states(13)
    ddq = np.random.default_rng(113).uniform(-5.0, 5.0, q.shape)
    lag = lagrangian(name)
    expected = np.einsum("nij,nj->ni", lag.mass_matrix(q), ddq) + lag.bias(q, dq)
    assert_close(_system(name).inverse_dynamics(q, dq, ddq), expected)


@pytest.mark.parametrize("name", ROBOTS)
def test_forward_dynamics_matches_lagrangian(name):
    q, dq = _states(14)
    tau = np.random.default_rng(114).uniform(-3.0, 3.0, (len(q), 1))
    lag = lagrangian(name)
    rhs = tau @ lag.actuation.T - lag.bias(q, dq)
    expected = np.linalg.solve(lag.mass_matrix(q), rhs[:, :, None])[:, :, 0]
    system = _system(name)
    assert_close(system.forward_dynamics(q, dq, tau), expected)
    # one input for the whole batch, shape (m,)
    rhs = lag.actuation[:, 0] * 1.5 - lag.bias(q, dq)
    expected = np.linalg.solve(lag.mass_matrix(q), rhs[:, :, None])[:, :, 0]
    assert_close(system.forward_dynamics(q, dq, np.array([1.5])), expected)


@pytest.mark.parametrize("name", ROBOTS)
def test_output_is_ground_position(name):
    """Cart position x, or wheel centre x = r_w (q_x + q_s)."""
    q, _ = _states(15)
    assert_close(_system(name).output(q), lagrangian(name).output(q))


@pytest.mark.parametrize("name", ROBOTS)
def test_energy_matches_lagrangian(name):
    """Energy differences (the potential's constant is arbitrary) against T + V."""
    q, dq = _states(16)
    lag, system = lagrangian(name), _system(name)
    origin = np.zeros((1, 2))
    expected = lag.kinetic(q, dq) + lag.potential(q) - lag.potential(origin)
    assert_close(system.energy(q, dq) - system.energy(origin, origin), expected)


@pytest.mark.parametrize("name", ROBOTS)
def test_energy_conserved_without_input(name):
    """3 s of free motion from a perturbed upright state, DOP853 at rtol 1e-10."""
    system = _system(name)
    zero = np.zeros(system.m)

    def rhs(_t, y):
        return np.concatenate([y[2:], system.forward_dynamics(y[:2], y[2:], zero)[0]])

    y0 = np.array([0.3, 0.2, -0.5, 0.4])
    sol = solve_ivp(rhs, (0.0, 3.0), y0, method="DOP853", rtol=1e-10, atol=1e-12, t_eval=np.linspace(0.0, 3.0, 301))
    assert sol.success, sol.message
    q, dq = sol.y[:2].T, sol.y[2:].T
    energy = system.energy(q, dq)
    scale = np.max(lagrangian(name).kinetic(q, dq))
    assert scale > 0.1  # the pendulum did fall: the check is not trivial
    assert np.max(np.abs(energy - energy[0])) / scale < DRIFT_TOL


@pytest.mark.parametrize("name", ROBOTS)
def test_blocks_match_full_matrices(name):
    system = _system(name)
    q, dq = _states(17)
    m = system.m
    qs, dqs = q[:, m:], dq[:, m:]
    mass = system.mass_matrix(q)
    for k in range(len(q)):
        assert_close(system.M_xx, mass[k, :m, :m])
    assert_close(system.M_xs(qs), mass[:, :m, m:])
    assert_close(system.M_ss(qs), mass[:, m:, m:])
    assert_close(system.h_s(qs, dqs), system.bias(q, dq)[:, m:])
    assert_close(system.G_s(qs), system.gravity(q)[:, m:])
