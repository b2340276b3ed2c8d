"""What the planner of a two-wheeler that steers needs, checked with evidence (robots with a differential drive).

The paper's properties (i)–(xi) are decided, as for every robot, on the model along the heading
(the planar System: the two-wheeler driving straight). In the plane two more apply:

* ``plane_symmetry``: the constrained dynamics ``M_ν ν̇ + b`` do not depend on the position,
  the heading or the wheel angles, so the pitch can be inverted along any path from its speed
  and yaw rate alone. Measured at random positions, headings, wheel angles, pitches and
  velocities, through the full tree's RNEA with ``G(ψ)``, against the reference evaluation.
* ``pitch_hyperbolic``: the pitch's zero dynamics are hyperbolic, one rate unstable, at every
  steady speed and yaw rate of the envelope (``|s| ≤ 2`` m/s, ``|ω| ≤ 2`` rad/s: what a path of the
  bundled sizes reaches, and the planner records its own peak speed and yaw rate): at each, the
  steady pitch ``θ*`` where the unactuated row balances and the roots of its linearisation
  ``a λ² + c λ + k = 0``. A yaw rate shifts ``θ*`` and the rate (its centrifugal term).

And one planner does not apply: the paper's takes the shape as constant linear maps of the
output's acceleration in the world frame, but a two-wheeler's pitch answers the acceleration
along its heading, which turns with the path (:func:`paper_method_reason`, shown by the lean a
unit world-x acceleration asks for at heading 0 and at heading π/2). The report says so under
``not_applicable``, and the paper planner refuses these robots with that reason.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from .registry import RELATIVE_TOL, Neighbourhood, PropertyResult, _result, register

__all__ = ["PLANE_PROPERTIES", "SPEED_ENVELOPE", "YAW_RATE_ENVELOPE", "paper_method_reason", "steady_pitch"]

#: The properties of this module, in the order they are checked.
PLANE_PROPERTIES = ("plane_symmetry", "pitch_hyperbolic")

#: The steady speeds [m/s] and yaw rates [rad/s] up to which ``pitch_hyperbolic`` checks.
SPEED_ENVELOPE, YAW_RATE_ENVELOPE = 2.0, 2.0


def _steers(system) -> bool:
    return getattr(system, "differential", None) is not None


@register("plane_symmetry", "constrained dynamics independent of position, heading and wheel angles",
          applies=_steers)
def _plane_symmetry(nb: Neighbourhood) -> PropertyResult:
    """``M_ν ν̇ + b`` at 8 random positions, headings, wheel angles, pitches and velocities, through the full
    tree's RNEA with ``G(ψ)`` and ``Ġν``, against the reference evaluation at ``x = y = ψ = 0``: the largest
    difference, relative to the largest force (:data:`RELATIVE_TOL`)."""
    drive = nb.system.differential
    rng = np.random.default_rng(1)
    model, data = drive.model, drive.model.createData()
    worst, scale = 0.0, 0.0
    for _ in range(8):
        x, y, psi = rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-math.pi, math.pi)
        theta = drive.theta_eq + rng.uniform(-0.3, 0.3)
        wheels = rng.uniform(-math.pi, math.pi, 2)
        nu, dnu = rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3)
        G = drive.velocity_map(psi - drive.heading_offset)
        a = G @ dnu + drive.velocity_bias(psi - drive.heading_offset, nu)
        q = drive.configuration(x, y, psi, theta, wheels)
        here = G.T @ pin.rnea(model, data, q, G @ nu, a)
        reference = drive.inverse(np.array([theta]), nu[None], dnu[None])[0] + drive.resistance_force(nu)[0]
        worst = max(worst, float(np.abs(here - reference).max()))
        scale = max(scale, float(np.abs(reference).max()))
    tol = RELATIVE_TOL * max(scale, 1e-12)
    return _result("plane_symmetry", worst <= tol, {"headline": "max_deviation", "max_deviation": worst, "scale": scale, "samples": 8}, tol,
                   f"the constrained dynamics change with the position, heading or wheel angles by {worst:.3g} "
                   "(a wheel whose mass is off its axle, or a body not carried by the axle); the path's pitch "
                   "cannot be found from its speed and yaw rate alone")


def steady_pitch(drive, s: float, omega: float, *, iterations: int = 30) -> tuple[float, np.ndarray]:
    """The steady pitch ``θ*`` [rad] at speed ``s`` [m/s] and yaw rate ``omega`` [rad/s], and the roots (2,) [1/s]
    of the unactuated row's linearisation there (Newton on ``n·b(θ, (s, ω, 0)) = 0``, derivatives by central
    differences of 1e-6)."""
    n, h = drive.unactuated, 1e-6
    row = lambda th, rate=0.0: float(n @ drive.bias(th, np.array([s, omega, rate])))  # noqa: E731
    theta = drive.theta_eq
    for _ in range(iterations):
        k = (row(theta + h) - row(theta - h)) / (2 * h)
        step = row(theta) / k
        theta -= step
        if abs(step) < 1e-13:
            break
    a = float(n @ drive.mass(theta)[:, 2])
    k = (row(theta + h) - row(theta - h)) / (2 * h)
    c = (row(theta, h) - row(theta, -h)) / (2 * h)
    return theta, np.roots([a, c, k])


@register("pitch_hyperbolic", "pitch zero dynamics hyperbolic at every speed and yaw rate of the envelope",
          applies=_steers)
def _pitch_hyperbolic(nb: Neighbourhood) -> PropertyResult:
    """On a 5 × 5 grid of steady speeds and yaw rates over the envelope, the steady pitch and the roots of the
    unactuated row's linearisation there (:func:`steady_pitch`): every root's real part away from 0 and one
    positive (an unstable rate) at every point."""
    drive = nb.system.differential
    speeds = np.linspace(-SPEED_ENVELOPE, SPEED_ENVELOPE, 5)
    rates = np.linspace(-YAW_RATE_ENVELOPE, YAW_RATE_ENVELOPE, 5)
    worst, unstable, pitches, at_rest = math.inf, math.inf, [], None
    for s in speeds:
        for w in rates:
            theta, roots = steady_pitch(drive, float(s), float(w))
            pitches.append(theta)
            real = np.sort(roots.real)
            worst = min(worst, float(np.abs(real).min()))
            unstable = min(unstable, float(real.max()))
            if s == 0 and w == 0:
                at_rest = real.tolist()
    tol = 1e-6
    holds = worst > tol and unstable > tol
    evidence = {"headline": "min_unstable_rate", "speed_envelope_m_s": SPEED_ENVELOPE, "yaw_rate_envelope_rad_s": YAW_RATE_ENVELOPE,
                "rates_at_rest": at_rest, "min_abs_real_rate": worst, "min_unstable_rate": unstable,
                "steady_pitch_range_rad": [float(min(pitches)), float(max(pitches))]}
    hangs = at_rest is not None and max(at_rest) <= tol  # no unstable rate upright: the COM is below the axle
    return _result("pitch_hyperbolic", holds, evidence, tol,
                   f"somewhere in the envelope the pitch's zero dynamics have a rate of real part {worst:.3g} 1/s: "
                   "not hyperbolic, so the bounded pitch of a path is not unique there"
                   + ("; at rest they have no unstable rate: the body's centre of mass hangs below the axle, so it "
                      "swings rather than balances (check the COM offsets of the body's <inertial>)" if hangs else ""))


def paper_method_reason(system) -> str | None:
    """Why the paper's planner does not apply to ``system`` (a two-wheeler that steers), or None if it may.

    The static lean that holds a unit forward acceleration (the unactuated row: ``n·M_ν[:, 0]`` over
    its stiffness ``∂(n·b)/∂θ``) is what a world-x acceleration asks for at heading 0, and none at
    heading π/2: no constant map from the output's acceleration in the world frame to the lean exists.
    """
    drive = getattr(system, "differential", None)
    if drive is None:
        return None
    n, h = drive.unactuated, 1e-6
    a = float(n @ drive.mass(drive.theta_eq)[:, 0])
    k = float(n @ (drive.bias(drive.theta_eq + h, np.zeros(3)) - drive.bias(drive.theta_eq - h, np.zeros(3)))) / (2 * h)
    lean = -a / k
    return (f"a two-wheeler's pitch answers the acceleration along its heading, which turns with the path: a unit "
            f"world-x acceleration asks for {lean:.3g} rad of lean at heading 0 and none at heading pi/2, so the "
            "paper's constant maps from the output's acceleration to the shape do not exist; the exact planner plans it")
