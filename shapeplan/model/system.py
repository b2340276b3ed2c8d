"""The System: a Pinocchio model seen in the planner's coordinates.

A :class:`System` is the one place that knows Pinocchio's conventions (joint order,
``nq`` against ``nv``, continuous joints, couplings). Everything downstream works with

* ``q = [q_x; q_s]``, shape ``(n,)`` or ``(N, n)``: the *decoupled* coordinates,
  ``q_x`` the external variables (``m`` of them when the input coupling could be
  removed), ``q_s`` the shape variables, with the origin at the upright equilibrium;
* the matrices of METHOD.md eq. (3)/(5) in those coordinates: ``M_xx``, ``M_xs(q_s)``,
  ``M_ss(q_s)``, ``h_s(q_s, q̇_s)``, ``G_s(q_s)``, and the actuation ``F`` (``[I; 0]``
  when property (i) holds);
* the tracked output ``y = C q + y0`` (ground-plane position of the ball centre, the
  wheel centre or the cart), shape ``(N, p)``.

Coordinates, from Pinocchio outwards::

    v_full = Gc r_dot                   couplings (mimic, rolling): constant Gc (nv_full, n_r)
    r      = r_eq + T^{-1} q            T = [Fᵀ; S]: q_x = Fᵀ (r - r_eq), q_s = S (r - r_eq)
    v_full = P q_dot,   P = Gc T^{-1}   so  M(q) = Pᵀ M_full P,  h = Pᵀ h_full,  F' = T^{-T} Gcᵀ B

The System reaches Pinocchio through one :class:`~shapeplan.model.joint_space.JointSpaceDynamics`:
the loader's, on which the structure was found in ``r`` (``P = Gc``), taken to ``q`` by the
change of coordinates above.

Rolling resistance (:mod:`shapeplan.model.rolling_resistance`, zero unless asked for with
:meth:`System.with_rolling_resistance` or ``load(..., rolling_resistance=...)``) is a generalized
force ``Q_r(q̇)`` outside the mechanism: :meth:`System.inverse_dynamics`,
:meth:`System.inverse_dynamics_along_output` and :meth:`System.forward_dynamics` include it
(``M q̈ + h = F τ + Q_r``); ``bias``, ``gravity``, the shape-row blocks and the properties are
the mechanism's own.

All inputs are validated for shape and finiteness; all outputs are batched ``(N, ...)``.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from .joint_space import JointSpaceDynamics
from .model_info import ModelInfo

__all__ = ["System", "require_system"]


@dataclass(frozen=True)
class Coordinates:
    """How the System's coordinates were derived (for reports; nothing downstream reads joint names).

    Attributes:
        independent: Names of the independent coordinates ``r`` (joint names; ``"j[k]"`` for
            component k of a multi-DoF joint), shape (n_r,).
        external: Indices into ``independent`` of the external variables (M does not depend on them).
        shape: Indices into ``independent`` of the shape variables.
        actuators: Names of the inputs, shape (m,).
        decoupled: Whether the linear change of coordinates removed the input coupling.
        T: The change of coordinates ``q = T (r - r_eq)``, shape (n, n).
        r_eq: The upright equilibrium in ``r``, shape (n,).
        max_dM: Largest ``|∂M/∂r_k|`` found for each independent coordinate, shape (n_r,).
    """

    independent: tuple[str, ...]
    external: tuple[int, ...]
    shape: tuple[int, ...]
    actuators: tuple[str, ...]
    decoupled: bool
    T: np.ndarray
    r_eq: np.ndarray
    max_dM: np.ndarray

    @property
    def external_names(self) -> list[str]:
        return [self.independent[i] for i in self.external]

    @property
    def shape_names(self) -> list[str]:
        return [self.independent[i] for i in self.shape]

    def describe(self, digits: int = 6) -> list[str]:
        """One line per decoupled coordinate, e.g. ``"q_x[0] = 9.45 ball_x - 1 lean_y"``."""
        lines = []
        n_x = len(self.external)
        for i, row in enumerate(self.T):
            label = f"q_x[{i}]" if i < n_x else f"q_s[{i - n_x}]"
            terms = [
                f"{c:+.{digits}g} ({self.independent[k]} - {self.r_eq[k]:.{digits}g})"
                if abs(self.r_eq[k]) > 0
                else f"{c:+.{digits}g} {self.independent[k]}"
                for k, c in enumerate(row)
                if abs(c) > 1e-14
            ]
            lines.append(f"{label} = " + " ".join(terms))
        return lines


def _as_batch(a, width: int, what: str) -> np.ndarray:
    """Validate ``a`` as (width,) or (N, width) finite floats; return (N, width)."""
    arr = np.asarray(a, dtype=float)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != width:
        raise ValueError(f"{what} must have shape ({width},) or (N, {width}), got {np.shape(a)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{what} contains non-finite values")
    return arr


class System:
    """An underactuated mechanical system in decoupled coordinates (see module docstring).

    Built by :func:`shapeplan.load`; not constructed by hand. Every Pinocchio quantity comes from
    one :class:`~shapeplan.model.joint_space.JointSpaceDynamics` in the coordinates ``q``: the one
    the structure was found on, after the change of coordinates ``r = r_eq + T⁻¹ q``.

    Attributes:
        name: Robot name (``<robot name>``).
        path: URDF file it came from.
        n: Number of coordinates.
        m: Number of inputs.
        n_x, n_s: Numbers of external and shape variables (``n_x = n_s = m`` for the class).
        coordinates: How the coordinates were derived (:class:`Coordinates`).
        output_link: Link whose ground-plane position is the tracked output.
        output_axes: World axes of the output components, e.g. ``("x", "y")`` or ``("x",)``.
    """

    def __init__(
        self,
        *,
        name: str,
        path: Path | None,
        dynamics: JointSpaceDynamics,
        B_full: np.ndarray,
        coordinates: Coordinates,
        output_link: str,
        output_frame: int,
        equilibrium=None,
        inertia_scale: float = 1.0,
        urdf_xml: str = "",
        model_info=None,
        effort_limits: np.ndarray | None = None,
    ):
        """``dynamics`` is the model's in its independent coordinates ``r`` (``v_full = Gc ṙ``,
        :meth:`~shapeplan.model.joint_space.JointSpaceDynamics.in_coordinates` gives it in ``q``);
        ``B_full`` (nv_full, m) the inputs' generalized forces on Pinocchio's joints."""
        self.name = name
        self.path = path
        #: The URDF text the model was built from (re-rooted when the file's root is a free body).
        self.urdf_xml = urdf_xml
        #: What the loader did to the file (:class:`shapeplan.model.model_info.ModelInfo`).
        self.model_info = model_info if model_info is not None else ModelInfo()
        self.coordinates = coordinates
        self.n = coordinates.T.shape[0]
        self.m = B_full.shape[1]
        #: The inputs' generalized forces on Pinocchio's joints, (nv, m) (``urdf_efforts`` reads them).
        self.B_full = np.asarray(B_full, float)
        self.n_x = len(coordinates.external)
        self.n_s = len(coordinates.shape)
        T_inv = np.linalg.inv(coordinates.T)
        self._dynamics = dynamics.in_coordinates(T_inv, coordinates.r_eq)
        #: v_full = P q_dot, shape (nv_full, n)
        self.P = self._dynamics.P
        #: Actuation in these coordinates, shape (n, m): generalized force = F @ tau.
        self.F = T_inv.T @ (dynamics.P.T @ B_full)
        self.F[np.abs(self.F) < 1e-13 * max(1.0, np.abs(self.F).max(initial=0.0))] = 0.0
        self.output_link = output_link
        self._output_frame = output_frame
        #: The upright equilibrium found by the loader (:class:`shapeplan.model.structure.Equilibrium`).
        self.equilibrium = equilibrium
        #: max ``|M|`` over the samples used to find the structure (scale of the tolerances).
        self.inertia_scale = inertia_scale
        #: Magnitude of gravity [m/s^2].
        self.gravity_magnitude = float(np.linalg.norm(self.model.gravity.linear))
        #: Each input's rating [N m or N], shape (m,); inf where the URDF gives none.
        self.effort_limits = (np.full(self.m, np.inf) if effort_limits is None
                              else np.asarray(effort_limits, dtype=float).reshape(self.m).copy())
        #: The rolling-resistance law (:class:`~shapeplan.model.rolling_resistance.RollingResistance`), or None.
        self.resistance = None
        #: The two-wheeler's drive in the plane (:class:`~shapeplan.model.differential.DifferentialDrive`),
        #: or None: a robot whose wheels steer is planned and simulated in the plane by it.
        self.differential = None
        self._fit_output()

    @property
    def rolling_resistance(self) -> float:
        """The rolling-resistance coefficient [m] (the resisting torque per newton of load); 0 rolls freely."""
        return 0.0 if self.resistance is None else self.resistance.coefficient

    def with_rolling_resistance(self, coefficient: float, *, speed_scale: float | None = None) -> "System":
        """The same robot on a floor that resists its rolling with ``coefficient`` [m] (MuJoCo's convention).

        The ball or wheels meet a torque ``coefficient × m g`` against their rolling, smooth through
        rest below ``speed_scale`` [m/s] (default :data:`~shapeplan.model.rolling_resistance.SPEED_SCALE`;
        :mod:`shapeplan.model.rolling_resistance`); planners, plants and controllers of the twin all
        include it. ``0`` gives the robot without it.

        Raises:
            InputError: ``coefficient`` is negative, not finite, not below the rolling radius, or
                not 0 for a robot with no rolling contact (a cart on a rail).
        """
        from .rolling_resistance import SPEED_SCALE, rolling_resistance_of

        twin = copy.copy(self)
        scale = SPEED_SCALE if speed_scale is None else speed_scale
        twin.resistance = rolling_resistance_of(self, coefficient, scale)
        if self.differential is not None:  # a two-wheeler in the plane: each wheel meets its own share
            twin.differential = self.differential.with_rolling_resistance(twin.rolling_resistance, scale)
        return twin

    def resistance_force(self, dq) -> np.ndarray:
        """The rolling resistance's generalized force ``Q_r(q̇)``, shape (N, n); zeros without it."""
        dq = _as_batch(dq, self.n, "dq")
        if self.resistance is None:
            return np.zeros_like(dq)
        return self.resistance.generalized_force(self.C, dq)

    @property
    def model(self):
        """The Pinocchio model (``pinocchio.Model``, loaded without mimic; couplings applied through ``P``)."""
        return self._dynamics.model

    @property
    def output_frame(self) -> int:
        """Pinocchio frame id of the output link's frame."""
        return self._output_frame

    @property
    def curved_chart(self) -> bool:
        """Whether the coordinates reach Pinocchio's configuration through a curved chart (a free-flyer or
        spherical joint), so that derivatives need its Jacobian, not the identity."""
        return self._dynamics.chart.general

    @property
    def actuation(self) -> np.ndarray:
        """Actuation matrix F in these coordinates, shape (n, m) (``[I; 0]`` when (i) holds)."""
        return self.F

    # ------------------------------------------------------------------ Pinocchio side
    def is_length(self, coordinate: str) -> bool:
        """Whether an independent coordinate (``"joint"`` or ``"joint[k]"``) is a length [m], from its joint type."""
        joint, _, index = coordinate.partition("[")
        if not self.model.existJointName(joint):
            return False
        kind = self.model.joints[self.model.getJointId(joint)].shortname()
        k = int(index.rstrip("]") or 0)
        if kind.startswith("JointModelP") and kind != "JointModelPlanar":
            return True  # PX, PY, PZ, PrismaticUnaligned
        return (kind == "JointModelPlanar" and k < 2) or (kind == "JointModelFreeFlyer" and k < 3)

    @property
    def input_units(self) -> list[str]:
        """Unit of each input, (m,): "N" when it drives prismatic coordinates only, else "N·m".

        The external coordinate work-conjugate to an input is then a length [m] or an angle [rad].
        """
        B = self.coordinates.T.T @ self.F  # the inputs' generalized forces on the independent coordinates
        units = []
        for column in B.T:
            driven = np.flatnonzero(np.abs(column) > 1e-9 * np.abs(column).max(initial=0.0))
            names = [self.coordinates.independent[i] for i in driven]
            units.append("N" if names and all(self.is_length(n) for n in names) else "N·m")
        return units

    def to_configuration(self, q) -> np.ndarray:
        """Pinocchio joint configuration for display, shape (N, nq)."""
        return self._dynamics.configurations(_as_batch(q, self.n, "q"))

    # ------------------------------------------------------------------ the URDF's terms
    def urdf_state(self, q, dq):
        """The state ``q``, ``q̇`` (n,) in the URDF's terms (:func:`shapeplan.model.urdf_state.urdf_state`).

        A System whose wheels steer (:attr:`differential`) takes its drive's Pinocchio
        configuration (nq,) and velocity (nv,) of ``differential.model`` instead
        (:func:`shapeplan.model.plane_state.urdf_state`).
        """
        if self.differential is not None:
            from .plane_state import urdf_state as plane_urdf_state

            return plane_urdf_state(self, q, dq)
        from .urdf_state import urdf_state

        return urdf_state(self, q, dq)

    def state_from_urdf(self, positions, velocities=None, *, root_pose=None, root_twist=None, yaw="refuse",
                        max_roll=None, max_height=None):
        """``(q, v)``, the Pinocchio configuration (nq,) and velocity (nv,) :meth:`Controller.step
        <shapeplan.loop.controller.Controller.step>` takes, of a state in the URDF's terms
        (:func:`shapeplan.model.urdf_state.state_from_urdf`).

        A System whose wheels steer (:attr:`differential`) gets its drive's ``(q, v)`` on
        ``differential.model``, the heading a coordinate (``yaw`` does not apply), its axle's roll
        and height off the floor dropped up to ``max_roll`` [rad] and ``max_height`` [m] and refused
        beyond (:func:`shapeplan.model.plane_state.state_from_urdf`, whose defaults None takes).
        """
        if self.differential is not None:
            from .plane_state import MAX_HEIGHT, MAX_ROLL, state_from_urdf as plane_state_from_urdf

            return plane_state_from_urdf(self, positions, velocities, root_pose=root_pose, root_twist=root_twist,
                                         max_roll=MAX_ROLL if max_roll is None else max_roll,
                                         max_height=MAX_HEIGHT if max_height is None else max_height)
        from .urdf_state import state_from_urdf

        return state_from_urdf(self, positions, velocities, root_pose=root_pose, root_twist=root_twist, yaw=yaw)

    def coordinates_of(self, q_full, v_full) -> tuple[np.ndarray, np.ndarray]:
        """``(q, q̇)`` (n,) each of a Pinocchio configuration (nq,) and velocity (nv,)
        (:func:`shapeplan.model.urdf_state.coordinates_of`): the inverse of :meth:`configuration`."""
        from .urdf_state import coordinates_of

        return coordinates_of(self, q_full, v_full)

    def urdf_efforts(self, tau, q=None) -> dict:
        """The inputs ``tau`` (m,) as efforts on the URDF's joints (:func:`shapeplan.model.urdf_state.urdf_efforts`).

        A System whose wheels steer takes the two wheel torques (2,) [N m] (left, right) and gives
        each wheel joint ``sign × τ_j`` (:func:`shapeplan.model.plane_state.urdf_efforts`).
        """
        if self.differential is not None:
            from .plane_state import urdf_efforts as plane_urdf_efforts

            return plane_urdf_efforts(self, tau, q)
        from .urdf_state import urdf_efforts

        return urdf_efforts(self, tau, q)

    def configuration(self, q) -> np.ndarray:
        """Pinocchio joint configuration of one state ``q`` (n,), shape (nq,), without batch overhead.

        For control loops; :meth:`to_configuration` is the batched, validated form.
        """
        return self._dynamics.configuration(q)

    # ------------------------------------------------------------------ full dynamics
    def mass_matrix(self, q) -> np.ndarray:
        """Inertia matrix M(q) in [kg m^2]-type units, shape (N, n, n).

        One sample by Pinocchio's CRBA; a batch by one weightless batched RNEA whose column j
        at each sample is the acceleration ``P e_j`` (the same matrix, to rounding).
        """
        return self._dynamics.mass_matrices(self.to_configuration(q))

    def bias(self, q, dq) -> np.ndarray:
        """h(q, q̇) = C(q, q̇) q̇ + G(q), shape (N, n)."""
        q = _as_batch(q, self.n, "q")
        dq = _as_batch(dq, self.n, "dq")
        Qf = self.to_configuration(q)
        return self._dynamics.rnea(Qf, dq @ self.P.T, np.zeros((q.shape[0], self.P.shape[0]))) @ self.P

    def gravity(self, q) -> np.ndarray:
        """G(q) = ∂V/∂q, shape (N, n)."""
        q = _as_batch(q, self.n, "q")
        Qf = self.to_configuration(q)
        Z = np.zeros((q.shape[0], self.P.shape[0]))
        return self._dynamics.rnea(Qf, Z, Z) @ self.P

    def inverse_dynamics(self, q, dq, ddq) -> np.ndarray:
        """Generalized forces the inputs must supply, M q̈ + h − Q_r(q̇) (Q_r the rolling resistance), shape (N, n)."""
        q = _as_batch(q, self.n, "q")
        dq = _as_batch(dq, self.n, "dq")
        ddq = _as_batch(ddq, self.n, "ddq")
        Qf = self.to_configuration(q)
        f = self._dynamics.rnea(Qf, dq @ self.P.T, ddq @ self.P.T) @ self.P
        return f if self.resistance is None else f - self.resistance.generalized_force(self.C, dq)

    def inverse_dynamics_along_output(self, output, shape) -> np.ndarray:
        """Generalized forces M q̈ + h − Q_r along the state whose output is ``output`` at shape ``shape``.

        The external variables (and their derivatives) are the ones the output implies at
        that shape, ``q_x = C_x⁻¹ (y − y0 − C_s q_s)``; the state then goes to Pinocchio in one
        batched RNEA pass, without forming ``q`` itself (the planners' judging pass). The rolling
        resistance ``Q_r = Cᵀ f(ẏ)`` depends on the output's velocity alone, so along a given
        output it is a known force, not a function of the shape.

        Args:
            output: Output and its first two time derivatives, (3, N, p), in [m], [m/s], [m/s^2].
            shape: Shape and its first two time derivatives, (3, N, n_s), in [rad], [rad/s], [rad/s^2].

        Returns:
            (N, n), in the units of :meth:`inverse_dynamics`.
        """
        output, shape = np.asarray(output, dtype=float), np.asarray(shape, dtype=float)
        N, p = output.shape[1], self.C.shape[0]
        if output.shape != (3, N, p) or shape.shape != (3, N, self.n_s):
            raise ValueError(f"output must have shape (3, N, {p}) and shape (3, N, {self.n_s}), got {output.shape} "
                             f"and {shape.shape}")
        by_output, by_shape, offset = self._output_maps()
        U = output.reshape(3 * N, p) @ by_output + shape.reshape(3 * N, self.n_s) @ by_shape
        Qf = self._dynamics.chart(U[:N] + offset)
        f = self._dynamics.rnea(Qf, U[N : 2 * N], U[2 * N :]) @ self.P
        return f if self.resistance is None else f - self.resistance.force(output[1]) @ self.C

    def _output_maps(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pinocchio joint velocities per output and per shape rate ((p, nv), (n_s, nv)) and the position offset (nv,)."""
        cached = getattr(self, "_output_maps_cache", None)
        if cached is None:
            P_x, P_s = self.P[:, : self.n_x], self.P[:, self.n_x :]
            by_output = self.C_x_inverse.T @ P_x.T
            by_shape = P_s.T - self.C_s.T @ by_output
            cached = self._output_maps_cache = (by_output, by_shape, self._dynamics.u0 - self.y0 @ by_output)
        return cached

    def forward_dynamics(self, q, dq, tau) -> np.ndarray:
        """q̈ = M⁻¹ (F τ − h + Q_r), shape (N, n); ``tau`` (m,) or (N, m)."""
        q = _as_batch(q, self.n, "q")
        dq = _as_batch(dq, self.n, "dq")
        tau = _as_batch(tau, self.m, "tau")
        rhs = tau @ self.F.T - self.bias(q, dq)
        if self.resistance is not None:
            rhs = rhs + self.resistance.generalized_force(self.C, dq)
        return np.linalg.solve(self.mass_matrix(q), rhs[..., None])[..., 0]

    def gravity_jacobian(self, q) -> np.ndarray:
        """∂G/∂q from Pinocchio's analytic gravity derivatives, shape (N, n, n), [i, k] = ∂G_i/∂q_k."""
        return self._dynamics.gravity_jacobian_batch(_as_batch(q, self.n, "q"))

    def mass_derivatives(self, q) -> np.ndarray:
        """∂M/∂q from Pinocchio's analytic RNEA derivatives, shape (N, n, n, n), [k, i, j] = ∂M_ij/∂q_k.

        Column j of M is the RNEA at zero velocity and unit acceleration e_j minus gravity, so
        ``∂(M e_j)/∂q = ∂RNEA(q, 0, e_j)/∂q − ∂G/∂q`` (Pinocchio has no binding for ∂M/∂q).
        """
        return self._dynamics.mass_derivatives_batch(_as_batch(q, self.n, "q"))

    def energy(self, q, dq) -> np.ndarray:
        """Kinetic plus potential energy in [J], shape (N,)."""
        q = _as_batch(q, self.n, "q")
        dq = _as_batch(dq, self.n, "dq")
        M = self.mass_matrix(q)
        kinetic = 0.5 * np.einsum("ni,nij,nj->n", dq, M, dq)
        return kinetic + self._dynamics.potentials(self.to_configuration(q))

    def actuation_torques(self, q, dq, ddq) -> np.ndarray:
        """Inputs τ that produce ``ddq`` (least squares on F τ = M q̈ + h − Q_r), shape (N, m)."""
        tau_gen = self.inverse_dynamics(q, dq, ddq)
        return np.linalg.lstsq(self.F, tau_gen.T, rcond=None)[0].T

    # ------------------------------------------------------------------ shape-row blocks
    def _shape_full(self, qs) -> np.ndarray:
        qs = _as_batch(qs, self.n_s, "q_s")
        q = np.zeros((qs.shape[0], self.n))
        q[:, self.n_x :] = qs
        return q

    @property
    def M_xx(self) -> np.ndarray:
        """M_xx at the origin, shape (n_x, n_x) (constant when property (iv) holds); read-only."""
        cached = getattr(self, "_M_xx", None)
        if cached is None or cached[0] is not self._dynamics:  # once per model (a perturbed twin has its own)
            M_xx = self.mass_matrix(np.zeros(self.n))[0, : self.n_x, : self.n_x]
            M_xx.setflags(write=False)
            cached = self._M_xx = (self._dynamics, M_xx)
        return cached[1]

    def M_xs(self, qs) -> np.ndarray:
        """M_xs(q_s), shape (N, n_x, n_s)."""
        return self.mass_matrix(self._shape_full(qs))[:, : self.n_x, self.n_x :]

    def M_sx(self, qs) -> np.ndarray:
        """M_sx(q_s) = M_xs(q_s)ᵀ, shape (N, n_s, n_x)."""
        return self.M_xs(qs).transpose(0, 2, 1)

    def M_ss(self, qs) -> np.ndarray:
        """M_ss(q_s), shape (N, n_s, n_s)."""
        return self.mass_matrix(self._shape_full(qs))[:, self.n_x :, self.n_x :]

    def h_s(self, qs, dqs) -> np.ndarray:
        """Shape rows of h at q̇_x = 0: h_s(q_s, q̇_s), shape (N, n_s)."""
        q = self._shape_full(qs)
        dq = np.zeros_like(q)
        dq[:, self.n_x :] = _as_batch(dqs, self.n_s, "dq_s")
        return self.bias(q, dq)[:, self.n_x :]

    def G_s(self, qs) -> np.ndarray:
        """Shape rows of gravity G_s(q_s), shape (N, n_s)."""
        return self.gravity(self._shape_full(qs))[:, self.n_x :]

    def shape_rows(self, qs, dqs, ddqs) -> tuple[np.ndarray, np.ndarray]:
        """The dynamic constraint (7) ``M_sx q̈_x + r = 0`` in one batched pass.

        Args:
            qs, dqs, ddqs: Shape trajectory and its derivatives, each (N, n_s).

        Returns:
            ``(M_sx, r)`` with ``M_sx`` (N, n_s, n_x) and ``r = M_ss q̈_s + h_s`` (N, n_s).
            Costs ``n_x + 2`` batched RNEA calls.
        """
        q = self._shape_full(qs)
        N = q.shape[0]
        dq = np.zeros_like(q)
        ddq = np.zeros_like(q)
        dq[:, self.n_x :] = _as_batch(dqs, self.n_s, "dq_s")
        ddq[:, self.n_x :] = _as_batch(ddqs, self.n_s, "ddq_s")
        Qf = self.to_configuration(q)
        Ps = self.P[:, self.n_x :]
        rest = self._dynamics.rnea(Qf, dq @ self.P.T, ddq @ self.P.T) @ Ps
        Z = np.zeros((N, self.P.shape[0]))
        grav = self._dynamics.rnea(Qf, Z, Z) @ Ps
        M_sx = np.empty((N, self.n_s, self.n_x))
        for k in range(self.n_x):
            A = np.broadcast_to(self.P[:, k], (N, self.P.shape[0]))
            M_sx[:, :, k] = self._dynamics.rnea(Qf, Z, np.ascontiguousarray(A)) @ Ps - grav
        return M_sx, rest

    def coupling(self, qs) -> np.ndarray:
        """The coupling block M_sx(q_s), shape (N, n_s, n_x), from one weightless batched RNEA.

        ``M_sx`` is the block of the constraint (7) that multiplies ``q̈_x``; it depends on the
        shape only (property iv). Costs one batched RNEA call over ``n_x N`` samples.

        Args:
            qs: Shape, (N, n_s) [rad].
        """
        Qf = self.to_configuration(self._shape_full(qs))
        return self._dynamics.inertia_columns(Qf, self.P[:, : self.n_x])[:, self.n_x :]

    def shape_coefficients(self, qs, dqs) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The coefficients of the dynamic constraint, which are smooth functions of time.

        ``M_sx q̈_x + M_ss q̈_s + h_s = 0`` is linear in the accelerations; its coefficients
        depend only on the shape state. Planners evaluate them on a coarse grid and
        interpolate, while the accelerations (which carry the desired motion's kinks) stay
        on the fine grid.

        Args:
            qs, dqs: Shape trajectory and velocity, each (N, n_s).

        Returns:
            ``(M_sx, M_ss, h_s)``: (N, n_s, n_x), (N, n_s, n_s), (N, n_s). Costs two batched
            RNEA calls, over N and n_s N samples.
        """
        qs = _as_batch(qs, self.n_s, "q_s")
        dqs = _as_batch(dqs, self.n_s, "dq_s")
        N = qs.shape[0]
        Ps = self.P[:, self.n_x :]
        # the external variables at 0: M and h do not depend on them
        Qf = self._dynamics.chart(qs @ Ps.T + self._dynamics.u0)
        h_s = self._dynamics.rnea(Qf, dqs @ Ps.T, np.zeros((N, self.P.shape[0]))) @ Ps
        # M is symmetric: the shape rows of P^T M P are its shape columns, all from one weightless RNEA
        M_s = self._dynamics.inertia_columns(Qf, Ps).transpose(0, 2, 1)
        return M_s[:, :, : self.n_x], M_s[:, :, self.n_x :], h_s

    # ------------------------------------------------------------------ output
    def output_point(self, q) -> np.ndarray:
        """World position [m] of the output link's frame, shape (N, 3) (not only the ground-plane part)."""
        return self._dynamics.frame_positions(self.to_configuration(q), self._output_frame)

    def _fit_output(self) -> None:
        """``y = C q + y0`` for the ground-plane components (C from the frame Jacobian at the origin) and its linearity."""
        base = self.output_point(np.zeros((1, self.n)))[0]
        J = self._dynamics.frame_jacobian(self._dynamics.u0.copy(), self._output_frame)
        Jx = J[:2, : self.n_x]  # ground-plane motion produced by the external variables
        if self.n_x == 1:
            rows = [int(np.argmax(np.abs(Jx[:, 0])))]
        else:
            rows = [0, 1]
        self.output_axes = tuple("xy"[r] for r in rows)
        self.C = J[rows]
        self.y0 = base[rows]
        rng = np.random.default_rng(0)
        probe = rng.uniform(-0.3, 0.3, size=(8, self.n))
        actual = self.output_point(probe)[:, rows]
        #: Largest deviation [m] of the output from its linear fit over a probe set.
        self.output_nonlinearity = float(np.abs(actual - (probe @ self.C.T + self.y0)).max())

    def output(self, q) -> np.ndarray:
        """Tracked output (ground-plane position of ``output_link``) in [m], shape (N, p)."""
        q = _as_batch(q, self.n, "q")
        if self.output_nonlinearity > 1e-9:
            return self.output_point(q)[:, [("xy").index(a) for a in self.output_axes]]
        return q @ self.C.T + self.y0

    @property
    def C_x(self) -> np.ndarray:
        """Output sensitivity to the external variables, shape (p, n_x)."""
        return self.C[:, : self.n_x]

    @property
    def C_x_inverse(self) -> np.ndarray:
        """``C_x⁻¹``, shape (n_x, p): external variables per output (the planners need C_x invertible); read-only."""
        cached = getattr(self, "_C_x_inverse", None)
        if cached is None:
            cached = self._C_x_inverse = np.linalg.inv(self.C_x)
            cached.setflags(write=False)
        return cached

    @property
    def C_s(self) -> np.ndarray:
        """Output sensitivity to the shape variables, shape (p, n_s)."""
        return self.C[:, self.n_x :]

    def perturbed(self, *, mass: float = 1.0, inertia: float = 1.0, com: float = 1.0) -> "System":
        """The same robot with every body's mass, rotational inertia and COM offset scaled.

        Used to simulate model mismatch: the structure (coordinates, actuation, output) is
        kept, the Pinocchio model's inertias change. Factors are dimensionless (1.2 = 20 %
        larger).
        """
        for name, value in (("mass", mass), ("inertia", inertia), ("com", com)):
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name} factor must be a positive number, got {value!r}")
        twin = copy.copy(self)
        twin._dynamics = self._dynamics.scaled(mass=mass, inertia=inertia, com=com)
        if self.differential is not None:
            twin.differential = self.differential.scaled(mass=mass, inertia=inertia, com=com)
        return twin

    def __repr__(self) -> str:
        return (
            f"System({self.name!r}, n={self.n}, m={self.m}, external={self.coordinates.external_names}, "
            f"shape={self.coordinates.shape_names})"
        )


def require_system(system, function: str) -> None:
    """InputError (``option="system"``) unless ``system`` is a :class:`~shapeplan.model.system.System`."""
    if not isinstance(system, System):
        hint = f"; load it first: {function}(shapeplan.load({system!r}), ...)" if isinstance(system, str) else ""
        raise InputError(f"{function}() takes a System (shapeplan.load(...)) as its first argument, got "
                         f"{type(system).__name__} {system!r}"[:300] + hint, option="system")
