"""``load``: URDF (+ optional sidecar) -> :class:`~shapeplan.model.system.System`.

Order of authority for which joints are actuated:

1. ``actuated=[...]`` (``--actuated j1,j2`` on the CLI): exactly those joints, each with a
   unit generalized force; every other joint is passive.
2. ``[[actuator]]`` entries of the sidecar and ``<transmission>`` elements of the URDF: in a
   file that has either, every other movable joint is passive.
3. Otherwise every independent 1-DoF joint with a ``<limit effort>`` > 0 is actuated; a joint
   with ``effort="0"`` or no ``effort`` at all has no motor. Floating, planar and spherical
   joints are never actuated by default.

Locked joints (``lock=``, the sidecar's ``[lock]``) are removed first: their transmissions and
actuator terms are dropped with a warning, and a file whose transmissions were all on locked
joints (fingers, say) falls back to rule 3.
"""

from __future__ import annotations

import math
import os
import tempfile
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
import pinocchio as pin

from ..errors import ActuationError, InputError, ModelError, SpecError
from .contact import find_free_root, find_sliding_contact
from .description import Description, read_description
from .differential import differential_of, steering_info
from .ground import Rerooted, reroot
from .joint_space import JointSpaceDynamics
from .locking import drop_locked_actuation, lock_model, reduce_couplings, resolve_locks
from .model_info import ModelInfo
from .robots import ERD_PREFIX, bundled_robots, bundled_urdf, erd_urdf
from .rolling_resistance import checked_coefficient
from .spec import DRIVES, Spec, find_spec, load_spec, resolve_couplings
from .structure import decoupling_transform, find_equilibrium, split_external_shape
from .system import Coordinates, System

__all__ = ["load", "resolve_target"]


def resolve_target(target: str | os.PathLike) -> Path:
    """A bundled robot name, ``erd:NAME`` (an example-robot-data robot) or a URDF path -> the URDF path."""
    text = str(target)
    if text.startswith(ERD_PREFIX):
        return erd_urdf(text[len(ERD_PREFIX):])
    bundled = bundled_urdf(text) if os.sep not in text and not text.endswith(".urdf") else None
    if bundled is not None:
        return bundled
    path = Path(target)
    if path.is_dir():
        raise ModelError(f"'{text}' is a directory; give a URDF file or one of the bundled robots: "
                         + ", ".join(bundled_robots()), path=None)
    if not path.exists():
        raise ModelError(
            f"'{text}' is neither a URDF file nor a bundled robot; bundled robots: "
            + ", ".join(bundled_robots()),
            path=None,
        )
    return path


def _build_model(description: Description) -> pin.Model:
    """Pinocchio model without mimic (couplings are applied as a constant matrix).

    Pinocchio reports the reason for a failure on file descriptor 2 only: capture it.
    """
    with tempfile.TemporaryFile(mode="w+b") as err:
        saved = os.dup(2)
        os.dup2(err.fileno(), 2)
        try:
            model = pin.buildModelFromXML(description.xml)
            failure = None
        except (ValueError, RuntimeError) as exc:  # Pinocchio's only signal of a bad file
            model, failure = None, exc
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        err.seek(0)
        said = err.read().decode(errors="replace").strip()
    if model is None:
        raise ModelError(f"Pinocchio could not build the model: {said or failure}", path=description.path)
    return model


def _independent_coordinates(model: pin.Model, couplings: dict) -> tuple[list[str], np.ndarray, np.ndarray]:
    """Independent coordinate names, coupling matrix Gc (nv, n_r) and offset (nv,)."""
    names: list[str] = []
    columns: dict[str, int] = {}
    for jid in range(1, model.njoints):
        jname = model.names[jid]
        joint = model.joints[jid]
        if jname in couplings or joint.nv == 0:
            continue
        columns[jname] = len(names)
        names.extend([jname] if joint.nv == 1 else [f"{jname}[{k}]" for k in range(joint.nv)])
    Gc = np.zeros((model.nv, len(names)))
    offset = np.zeros(model.nv)
    for jid in range(1, model.njoints):
        jname = model.names[jid]
        joint = model.joints[jid]
        if jname in couplings:
            leaders, off = couplings[jname]
            for leader, multiplier in leaders.items():
                Gc[joint.idx_v, columns[leader]] += multiplier
            offset[joint.idx_v] = off
        elif joint.nv > 0:
            for k in range(joint.nv):
                Gc[joint.idx_v + k, columns[jname] + k] = 1.0
    return names, Gc, offset


def _velocity_index(description: Description, model: pin.Model, joint_name: str, origin: str) -> int:
    """The velocity index of the 1-DoF joint an input names; ActuationError saying why it cannot be actuated.

    ``origin`` says who named it ("the actuated list", "a <transmission>", ...), for the message.
    """
    whole = description.joints.get(joint_name.rpartition("_")[0])
    if joint_name not in description.joints and whole is not None and whole.type == "spherical" \
            and model.existJointName(joint_name):
        return model.joints[model.getJointId(joint_name)].idx_v  # one axis of a spherical joint
    if joint_name in description.joints and description.joints[joint_name].type == "spherical":
        raise ActuationError(f"{origin} names spherical joint '{joint_name}', which is modelled as "
                             f"{joint_name}_x, {joint_name}_y, {joint_name}_z (3 DoF); actuate those axes",
                             path=description.path, element=f"joint '{joint_name}'")
    if joint_name not in description.joints:
        movable = ", ".join(j.name for j in description.movable_joints())
        raise ActuationError(
            f"{origin} names joint '{joint_name}', which is not in the model; movable joints: {movable}",
            path=description.path,
            element=f"joint '{joint_name}'",
        )
    joint = description.joints[joint_name]
    if joint.movable and not model.existJointName(joint_name) and joint.type != "spherical":
        raise ActuationError(f"{origin} names joint '{joint_name}', which is locked; unlock it or "
                             "actuate another joint", path=description.path, element=f"joint '{joint_name}'")
    if not joint.movable:
        raise ActuationError(
            f"{origin} names joint '{joint_name}', which is {joint.type} and cannot be actuated",
            path=description.path,
            element=f"joint '{joint_name}'",
        )
    pj = model.joints[model.getJointId(joint_name)]
    if pj.nv != 1:
        raise ActuationError(
            f"{origin} names joint '{joint_name}' of type {joint.type} with {pj.nv} degrees of freedom; "
            "only 1-DoF joints can be actuated",
            path=description.path,
            element=f"joint '{joint_name}'",
        )
    return pj.idx_v


def _actuation(
    description: Description, model: pin.Model, spec: Spec, couplings: dict, actuated: Sequence[str] | None,
    ground: Rerooted | None = None,
) -> tuple[np.ndarray, list[str], list[str]]:
    """Input matrix over full joint velocities, shape (nv, m), input names and where each came from.

    On a re-rooted free root, the joints that drive the contact (a body-ball joint, the wheel
    joints) become the ground model's inputs (:meth:`shapeplan.model.ground.Rerooted.drive_actuators`).
    """

    def idx_v(joint_name: str, origin: str) -> int:
        return _velocity_index(description, model, joint_name, origin)

    columns: list[np.ndarray] = []
    names: list[str] = []
    sources: list[str] = []
    drives: list[str] = list(ground.transmitted) if ground is not None and actuated is None else []
    drive_source: dict[str, str] = {j: "a <transmission>" for j in drives}

    def unit(joint_name: str, origin: str) -> None:
        if ground is not None and joint_name in ground.drive_joints:
            drives.append(joint_name)
            drive_source.setdefault(joint_name, origin)
            return
        col = np.zeros(model.nv)
        col[idx_v(joint_name, origin)] = 1.0
        columns.append(col)
        names.append(joint_name)
        sources.append(origin)

    if actuated is not None:
        if len(actuated) == 0:
            raise ActuationError("the list of actuated joints is empty", path=description.path)
        for joint_name in dict.fromkeys(actuated):
            unit(joint_name, "the actuated list")
    elif spec.actuators or description.transmissions:
        for act in spec.actuators:
            col = np.zeros(model.nv)
            for joint_name, coefficient in act.joints.items():
                col[idx_v(joint_name, f"actuator '{act.name}'")] += coefficient
            columns.append(col)
            names.append(act.name)
            sources.append("an [[actuator]] of the sidecar")
        for joint_name in description.transmissions:
            if description.joints[joint_name].movable:  # real files keep transmissions of fixed casters
                unit(joint_name, "a <ros2_control> command interface" if joint_name in description.commanded
                     else "a <transmission>")
    else:
        for joint in description.movable_joints():
            if joint.name in couplings or joint.type in ("floating", "planar", "spherical"):
                continue
            if not model.existJointName(joint.name):  # locked
                continue
            if joint.effort is None or joint.effort == 0.0:  # no <limit effort>: no motor
                continue
            unit(joint.name, f'<limit effort="{joint.effort:g}">' if math.isfinite(joint.effort) else
                 "an unrated motor (<limit effort> of float max, or a drive plugin without a torque)")
        if ground is not None:  # wheel joints follow the rolling, yet a wheel with an effort limit is a motor
            # the ground model removes a ball's drive joints from the tree: their efforts are in drive_limits
            for j in ground.drive_joints:
                effort = (description.joints[j].effort or 0.0) if j in description.joints \
                    else ground.drive_limits.get(j, 0.0)
                if effort > 0.0:
                    drives.append(j)
                    drive_source.setdefault(j, f'<limit effort="{effort:g}">')
    for act in ground.drive_actuators(drives) if ground is not None else ():
        col = np.zeros(model.nv)
        for joint_name, coefficient in act.joints.items():
            col[idx_v(joint_name, f"the ground drive '{act.name}'")] += coefficient
        columns.append(col)
        names.append(act.name)
        said = [drive_source.get(j) for j in act.name.split("+") if j in drive_source] or \
            [drive_source.get(j) for j in drive_source if act.name.startswith(j)]
        sources.append("the ground drive, from " + (", ".join(dict.fromkeys(s for s in said if s)) or "the file"))
    if not columns:  # a valid model with no motor: the checker says which properties that breaks
        return np.zeros((model.nv, 0)), names, sources
    return np.stack(columns, axis=1), names, sources


def _stand_on_ground(description: Description, sidecar: Spec,
                     locked: dict) -> tuple[Description, Spec, Rerooted | None]:
    """A free root re-rooted at its ground contact (:mod:`shapeplan.model.ground`); a world-rooted file as it is."""
    free = find_free_root(description) or find_sliding_contact(description, sidecar.ground)
    if free is None:
        if sidecar.ground is not None:
            raise SpecError(f"[ground] is for a URDF whose root is a free body, or whose ball or wheel slides on "
                            f"prismatic joints from the world, but the root link '{description.root}' is fixed to "
                            "the world and nothing slides on it like a ball or wheel; remove [ground]",
                            path=sidecar.path, element="[ground]")
        return description, sidecar, None
    rerooted = reroot(description, sidecar.ground, locked=locked, free=free)
    # the file's own warnings name its lines; those about the joints the ground model replaced go
    kept = tuple(w for w in description.warnings if not w.startswith(tuple(f"joint '{j}'" for j in rerooted.removed_joints)))
    description = replace(rerooted.description, warnings=kept)
    sidecar = replace(sidecar, couplings=sidecar.couplings + rerooted.couplings,
                      output_link=sidecar.output_link or rerooted.output_link)
    return description, sidecar, rerooted


def _search_bounds(description: Description, model: pin.Model, names: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """Bounds for the equilibrium search: joint limits where given, else ±1.25π [rad] / ±1 [m].

    Angles reach past ±π so that an upright at π (a pole modelled hanging down) is interior.
    """
    lo = np.full(len(names), -1.25 * np.pi)
    hi = np.full(len(names), 1.25 * np.pi)
    for k, name in enumerate(names):
        joint = description.joints.get(name)
        if joint is None:
            continue
        if joint.type == "prismatic":
            lo[k], hi[k] = -1.0, 1.0
        if joint.lower is not None and joint.upper is not None and joint.type != "continuous":
            if joint.upper > joint.lower:
                lo[k], hi[k] = max(lo[k], joint.lower), min(hi[k], joint.upper)
                if not lo[k] < hi[k]:
                    lo[k], hi[k] = joint.lower, joint.upper
    return lo, hi


def _default_output_link(description: Description, model: pin.Model, shape_joints: list[str], external_joints: list[str]) -> str:
    """The link carrying the shape joints nearest the root (ball centre, axle, cart)."""
    candidates = [j for j in shape_joints if j in description.joints]
    if candidates:
        first = min(candidates, key=model.getJointId)
        return description.joints[first].parent
    if external_joints:
        last = max((j for j in external_joints if j in description.joints), key=model.getJointId, default=None)
        if last is not None:
            return description.joints[last].child
    return description.root


@dataclass(frozen=True)
class _Prepared:
    """A description ready to build: read, sidecar applied, locks resolved, stood on the ground."""

    path: Path
    description: Description
    sidecar: Spec
    couplings: dict
    locked: dict
    rerooted: Rerooted | None
    model: pin.Model
    lock_warnings: tuple[str, ...]


def load(
    target: str | os.PathLike,
    *,
    actuated: Sequence[str] | None = None,
    spec: str | os.PathLike | None = None,
    seed: int = 0,
    lock: Mapping[str, float] | None = None,
    rolling_resistance: float = 0.0,
    drive: str | None = None,
) -> System:
    """Load a robot as a :class:`~shapeplan.model.system.System`.

    Two steps: prepare the description (read, sidecar, locks, the ground model) and build the
    System from it (actuation, structure, coordinates).

    Args:
        target: A bundled robot name (see ``shapeplan robots``) or a URDF path.
        actuated: Joint names to actuate, overriding transmissions and the sidecar (a string is one name).
        spec: Sidecar file; by default ``<stem>.shapeplan.toml`` beside the URDF, if present.
        seed: Seed of the samples used to find the structure.
        lock: Joints to hold still, ``{pattern: value}`` (fnmatch patterns on joint names,
            values in [rad] or [m]); entries override the sidecar's ``[lock]`` for the same
            pattern. See :mod:`shapeplan.model.locking`.
        rolling_resistance: Rolling-resistance coefficient of the floor [m] (MuJoCo's convention:
            a torque ``rolling_resistance × m g`` against the rolling of the ball or wheels; 1e-4 m
            is a hard floor's), which plans then anticipate; 0, the default, rolls freely
            (:meth:`System.with_rolling_resistance <shapeplan.model.system.System.with_rolling_resistance>`).
        drive: How two wheel motors drive the robot: ``"differential"`` (they steer: the robot
            moves in the plane, :mod:`shapeplan.model.differential`), ``"planar"`` (they act as one,
            along the heading), or None: the sidecar's ``[ground] drive``, else differential when
            the robot has two coaxial wheels with a motor each.

    Raises:
        ModelError: The file, a link, a joint, the sidecar or the actuation is unusable; the
            message names the culprit.
        InputError: An option is unusable (``rolling_resistance`` negative, or not 0 for a robot
            that does not roll).
    """
    if isinstance(actuated, str):  # one joint name, not its letters
        actuated = [actuated]
    if actuated is not None and (not isinstance(actuated, (list, tuple)) or
                                 not all(isinstance(name, str) and name for name in actuated)):
        raise InputError(f"actuated must be a joint name or a list of joint names, got {actuated!r}",
                         option="actuated")
    if spec is not None and not isinstance(spec, (str, os.PathLike)):
        raise InputError(f"spec must be the path of a sidecar file (.shapeplan.toml), got {type(spec).__name__} "
                         f"{spec!r}", option="spec")
    if lock is not None and not isinstance(lock, Mapping):
        raise InputError(f"lock must be a mapping {{pattern: value}} [rad or m], e.g. {{'arm_*': 0.0}}, got {lock!r}",
                         option="lock")
    if not isinstance(target, (str, os.PathLike)):
        raise InputError(f"load() takes a robot name or a URDF path, got {type(target).__name__} {target!r}",
                         option="target")
    if drive is not None and drive not in DRIVES:
        raise InputError(f"drive must be one of {', '.join(map(repr, DRIVES))} or None, got {drive!r}",
                         option="drive")
    resistance = checked_coefficient(rolling_resistance)
    system = _build_system(_prepare(target, spec, lock), actuated, seed, drive)
    return system.with_rolling_resistance(resistance) if resistance else system


def _prepare(target, spec, lock) -> _Prepared:
    """Read the description and its sidecar, resolve the locks, stand a free root on the ground, build the model."""
    path = resolve_target(target)
    description = read_description(path)
    spec_path = Path(spec) if spec is not None else find_spec(path)
    if spec_path is not None and not spec_path.is_file():
        raise ModelError(f"sidecar file '{spec_path}' does not exist", path=None)
    sidecar = load_spec(spec_path, description) if spec_path is not None else Spec()
    couplings = resolve_couplings(description, sidecar)
    patterns = {**sidecar.locks, **dict(lock or {})}
    locked = resolve_locks(description, patterns, couplings=couplings, option="lock") if patterns else {}
    description, sidecar, rerooted = _stand_on_ground(description, sidecar, locked)
    if rerooted is not None:
        couplings = resolve_couplings(description, sidecar)
    model = lock_model(_build_model(description), locked)
    couplings = reduce_couplings(couplings, locked)
    description, sidecar, lock_warnings = drop_locked_actuation(description, sidecar, locked)
    return _Prepared(path, description, sidecar, couplings, locked, rerooted, model, tuple(lock_warnings))


def _build_system(prepared: _Prepared, actuated, seed: int, drive: str | None = None) -> System:
    """The System of a prepared description: actuation, structure (split, upright, decoupling), output."""
    description, sidecar, rerooted, model = prepared.description, prepared.sidecar, prepared.rerooted, prepared.model
    names, Gc, offset = _independent_coordinates(model, prepared.couplings)
    B_full, input_names, input_sources = _actuation(description, model, sidecar, prepared.couplings, actuated,
                                                    rerooted)
    lock_warnings = prepared.lock_warnings + (() if sidecar.actuators else _idle_drive_warning(rerooted, input_names))
    dynamics = JointSpaceDynamics(model, Gc, offset)  # in the independent coordinates r: v_full = Gc ṙ
    coordinates, equilibrium, scale = _structure(description, model, dynamics, names, Gc.T @ B_full, input_names,
                                                 seed)
    shape_joints = [names[k].split("[")[0] for k in coordinates.shape]
    external_joints = [names[k].split("[")[0] for k in coordinates.external]
    output_link = sidecar.output_link or _default_output_link(description, model, shape_joints, external_joints)
    if not model.existFrame(output_link, pin.BODY):
        raise ModelError(f"output link '{output_link}' is not a link of the model", path=description.path)
    effort_limits = _effort_limits(description, model, B_full)
    for k, name in enumerate(input_names if rerooted is not None else ()):  # drive joints the ground model removed
        effort_limits[k] = min(effort_limits[k], rerooted.drive_limits.get(name, np.inf))
    info = ModelInfo(root="world" if rerooted is None else "floating",
                     ground=None if rerooted is None else rerooted.contact, locked=prepared.locked,
                     warnings=description.warnings + lock_warnings + (() if rerooted is None else rerooted.warnings),
                     ground_joints=() if rerooted is None else rerooted.generated_joints,
                     input_sources=tuple(input_sources))
    system = System(name=description.name, path=prepared.path, dynamics=dynamics, B_full=B_full,
                    coordinates=coordinates, output_link=output_link,
                    output_frame=model.getFrameId(output_link, pin.BODY), equilibrium=equilibrium,
                    inertia_scale=scale, urdf_xml=description.xml, model_info=info, effort_limits=effort_limits)
    ground = prepared.sidecar.ground
    system.differential = differential_of(system, rerooted, description,
                                          drive if drive is not None else ground.drive if ground is not None else None)
    if system.differential is not None:
        steering_info(system)
    return system


def _structure(description: Description, model: pin.Model, dynamics: JointSpaceDynamics, names: list[str],
               B_r: np.ndarray, input_names: list[str], seed: int):
    """``(coordinates, equilibrium, inertia scale)``: the external/shape split, the upright, the decoupling."""
    rng = np.random.default_rng(seed)
    samples = rng.uniform(-0.5, 0.5, size=(4 if len(names) > 12 else 6, len(names)))
    external, shape, max_dM, scale = split_external_shape(dynamics.mass, dynamics.mass_derivatives, samples)
    if np.linalg.matrix_rank(dynamics.mass(np.zeros(len(names)))) < len(names):
        massless = _massless_coordinates(dynamics.mass, names)
        raise ModelError(
            "the inertia matrix is singular: coordinate(s) " + ", ".join(massless)
            + " move no mass; give the links they move an <inertial> or make those joints fixed",
            path=description.path,
        )
    bounds = _search_bounds(description, model, names)
    equilibrium = find_equilibrium(dynamics.gravity, dynamics.potential, B_r, shape, bounds,
                                   gravity_jacobian=dynamics.gravity_jacobian, starts=16 if len(shape) <= 6 else 4,
                                   seed=seed)
    T, decoupled, _ = decoupling_transform(B_r, external, shape)
    coordinates = Coordinates(independent=tuple(names), external=tuple(external), shape=tuple(shape),
                              actuators=tuple(input_names), decoupled=decoupled, T=T, r_eq=equilibrium.r,
                              max_dM=max_dM)
    return coordinates, equilibrium, scale


def _idle_drive_warning(rerooted: Rerooted | None, input_names) -> tuple[str, ...]:
    """One line when the ball or wheels stand on the ground with no motor on them (what to name)."""
    if rerooted is None or not rerooted.drive_joints:
        return ()
    possible = {act.name for act in rerooted.drive_actuators(rerooted.drive_joints)}
    if possible & set(input_names):
        return ()
    joints = ", ".join(rerooted.drive_joints)
    return (f"no motor drives the {rerooted.contact.kind}: joint(s) {joints} have no <limit effort> > 0 and no "
            f"<transmission> or <ros2_control> command interface; name them with --actuated "
            f"{joints.replace(', ', ',')} (or [[actuator]] in the sidecar)",)


def _massless_coordinates(mass, names: list[str]) -> list[str]:
    M = mass(np.zeros(len(names)))
    diag = np.diag(M)
    bad = [names[k] for k in range(len(names)) if diag[k] <= 1e-12 * max(diag.max(), 1e-300)]
    if bad:
        return bad
    w, v = np.linalg.eigh(M)
    vec = v[:, 0]
    return [names[k] for k in np.flatnonzero(np.abs(vec) > 0.1)]


def _effort_limits(description: Description, model: pin.Model, B_full: np.ndarray) -> np.ndarray:
    """Saturation of each input from the URDF's ``<limit effort>``, shape (m,) [N m or N].

    Input k applies ``B_full[j, k] τ_k`` to each joint j it acts on (one joint for a plain
    joint motor or a ``<transmission>``; several for a sidecar ``[[actuator]]``, such as a
    motor between wheel and body). Each joint's effort caps that share, so the input's
    limit is the smallest ``effort_j / |B_full[j, k]|``. ``effort="0"`` (the URDF's "no
    motor here") and a joint without ``<limit>`` say nothing about the motor and are
    skipped; an input with no positive effort on any of its joints has no limit (inf).
    """
    limits = np.full(B_full.shape[1], np.inf)
    for jid in range(1, model.njoints):
        joint = description.joints.get(model.names[jid])
        pj = model.joints[jid]
        if joint is None or pj.nv != 1 or joint.effort is None or joint.effort <= 0:
            continue
        share = np.abs(B_full[pj.idx_v])
        active = share > 0
        limits[active] = np.minimum(limits[active], joint.effort / share[active])
    return limits
