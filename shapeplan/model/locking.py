"""Locking joints: holding the joints that are not part of the balancing problem at a pose.

Published robots carry arms, hands, turrets, camera tilts, hips and knees. For planning they
are held still: ``--lock 'JRA*,JLA*' --lock turret_pan=0.3`` on the CLI, a ``[lock]`` table in
the sidecar (``"JRA*" = 0.0``) or ``shapeplan.load(path, lock={"JRA*": 0.0})``. Patterns are
:func:`fnmatch.fnmatchcase` patterns on joint names; values are in [rad] (revolute,
continuous, each angle of a spherical joint) or [m] (prismatic).

Resolution rules (:func:`resolve_locks`):

- every pattern must match at least one lockable joint (1-DoF or spherical), else the error
  names the pattern and lists the movable joints; a spherical joint ``J`` is locked whole
  (each of its three angles at the value) or by its axes ``J_x``, ``J_y``, ``J_z`` (the
  revolute joints it is modelled by, see :mod:`shapeplan.model.description`);
- an exact joint name beats a wildcard pattern; two wildcards giving one joint different
  values are an error (the result would depend on their order);
- a value must be finite and inside the joint's ``<limit lower upper>`` when it has one;
- couplings (``<mimic>`` and sidecar ``[[coupling]]``) stay consistent: a joint whose leaders
  are all locked is locked at ``sum_k multiplier_k * value_k + offset``; a joint that follows
  a joint left free cannot be locked (lock its leader instead).

The loader applies the result with Pinocchio's ``buildReducedModel``.
"""

from __future__ import annotations

import fnmatch
import math
from typing import Iterable, Mapping

from ..errors import InputError

__all__ = ["LOCKABLE_TYPES", "parse_lock_options", "resolve_locks", "reduce_couplings", "lock_model",
           "model_joint_names", "drop_locked_actuation"]

#: Joint types a single value can hold still.
LOCKABLE_TYPES = ("revolute", "continuous", "prismatic", "spherical")
#: Slack on a joint's position limits when checking a lock value [rad or m].
_LIMIT_SLACK = 1e-12
_WILDCARDS = set("*?[")


def parse_lock_options(entries: Iterable[str], *, option: str = "--lock") -> dict[str, float]:
    """CLI ``--lock`` entries -> ``{pattern: value}``.

    Each entry is a comma-separated list of ``PATTERN`` or ``PATTERN=VALUE`` (VALUE in [rad]
    or [m], default 0). A later entry for the same pattern replaces an earlier one.

    Raises:
        InputError: An empty pattern, or a VALUE that is not a finite number.
    """
    out: dict[str, float] = {}
    for entry in entries:
        for item in str(entry).split(","):
            item = item.strip()
            if not item:
                raise InputError(f"{option} '{entry}' has an empty item; write PATTERN or PATTERN=VALUE, "
                                 "separated by commas", option=option)
            pattern, sep, text = item.partition("=")
            pattern = pattern.strip()
            if not pattern:
                raise InputError(f"{option} '{item}' has no joint pattern before '='", option=option)
            value = 0.0
            if sep:
                try:
                    value = float(text)
                except ValueError:
                    value = math.nan
                if not math.isfinite(value):
                    raise InputError(f"{option} '{item}': value '{text.strip()}' is not a finite number "
                                     "(give the joint position in rad or m, e.g. turret_pan=0.3)",
                                     option=option)
            out[pattern] = value
    return out


def resolve_locks(description, patterns: Mapping[str, float], *, couplings: Mapping | None = None,
                  option: str = "--lock") -> dict[str, float]:
    """Patterns -> the joints they lock and the value each is held at.

    Args:
        description: A :class:`~shapeplan.model.parsed_urdf.Description`.
        patterns: ``{pattern: value}``; fnmatch patterns on joint names, values in [rad] or [m].
        couplings: Resolved couplings ``{joint: ({leader: multiplier}, offset)}`` as returned by
            :func:`shapeplan.model.spec.resolve_couplings`; by default the URDF's ``<mimic>`` elements
            (each following its one leader).
        option: The option or table named in messages (``"--lock"``, ``"[lock]"``, ``"lock"``).

    Returns:
        ``{joint: value}`` in URDF joint order, including the followers of locked leaders.

    Raises:
        InputError: A pattern matches no lockable joint, a value is not a finite number or lies
            outside the joint's limits, two wildcards disagree, or a follower of a free joint
            is locked. The message names the pattern or joint and what to do.
    """
    if couplings is None:  # the URDF's own <mimic> elements
        couplings = {j.name: ({j.mimic.joint: j.mimic.multiplier}, j.mimic.offset)
                     for j in description.joints.values() if j.mimic is not None}
    types = _lock_targets(description)
    chosen = _match_patterns(description, types, patterns, option)
    _check_values(description, chosen, option)
    locked = _with_followers(couplings, chosen, option)
    return {name: locked[name] for name in types if name in locked}


def _lock_targets(description) -> dict[str, str]:
    """Every joint name a pattern may match, with its type, in URDF joint order.

    A spherical joint is locked whole, or one of the revolute joints it is modelled by.
    """
    types: dict[str, str] = {}
    for j in description.joints.values():
        types[j.name] = j.type
        if j.type == "spherical":
            types.update({f"{j.name}_{axis}": "revolute" for axis in "xyz"})
    return types


def _match_patterns(description, types: Mapping[str, str], patterns: Mapping[str, float],
                    option: str) -> dict[str, tuple[float, str]]:
    """``{joint: (value, pattern)}`` of the lockable joints the patterns match; an exact name beats a wildcard."""
    movable = [j.name for j in description.joints.values() if j.movable]
    exact: dict[str, tuple[float, str]] = {}
    wild: dict[str, tuple[float, str]] = {}
    for pattern, value in patterns.items():
        if not isinstance(pattern, str) or not pattern:
            raise InputError(f"{option}: a joint pattern must be a non-empty string, got {pattern!r}",
                             option=option)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise InputError(f"{option} '{pattern}': value {value!r} is not a finite number "
                             "(the joint position in rad or m)", option=option)
        matched = [name for name in types if fnmatch.fnmatchcase(name, pattern)]
        lockable = [n for n in matched if types[n] in LOCKABLE_TYPES]
        if not lockable:
            if matched:
                kinds = ", ".join(f"'{n}' ({types[n]})" for n in matched[:6])
                raise InputError(f"{option} '{pattern}' matches only joints that cannot be locked: {kinds}; "
                                 f"lockable types are {', '.join(LOCKABLE_TYPES)}", option=option)
            raise InputError(f"{option} '{pattern}' matches no joint of robot '{description.name}'; "
                             f"movable joints: {', '.join(movable) or '(none)'}", option=option)
        is_exact = not (_WILDCARDS & set(pattern))
        for name in lockable:
            table = exact if is_exact else wild
            if name in table and table[name][0] != float(value):
                raise InputError(f"{option}: patterns '{table[name][1]}' and '{pattern}' both lock joint "
                                 f"'{name}', at {table[name][0]:g} and {float(value):g}; "
                                 f"name the joint exactly to choose", option=option)
            table.setdefault(name, (float(value), pattern))
    return {**wild, **exact}


def _check_values(description, chosen: Mapping[str, tuple[float, str]], option: str) -> None:
    """Each value inside its joint's limits, and a spherical joint not locked whole and by an axis at once."""
    joints = description.joints
    for name, (value, pattern) in chosen.items():
        j = joints.get(name)
        if j is None:  # one axis of a spherical joint: unbounded
            whole = chosen.get(name.rsplit("_", 1)[0])
            if whole is not None and whole[0] != value:
                raise InputError(f"{option}: '{whole[1]}' locks spherical joint '{name.rsplit('_', 1)[0]}' at "
                                 f"{whole[0]:g} and '{pattern}' its axis '{name}' at {value:g}; lock one or the "
                                 "other", option=option)
            continue
        if j.type in ("revolute", "prismatic") and j.lower is not None and j.upper is not None \
                and j.upper > j.lower and not (j.lower - _LIMIT_SLACK <= value <= j.upper + _LIMIT_SLACK):
            unit = "m" if j.type == "prismatic" else "rad"
            raise InputError(f"{option} '{pattern}': value {value:g} {unit} for joint '{name}' is outside "
                             f"its limits [{j.lower:g}, {j.upper:g}] {unit}", option=option)


def _with_followers(couplings: Mapping, chosen: Mapping[str, tuple[float, str]], option: str) -> dict[str, float]:
    """The chosen values with the followers of locked leaders; an explicit value must agree with its leaders'."""
    locked = {name: value for name, (value, _) in chosen.items()}
    changed = True
    while changed:
        changed = False
        for name, (leaders, offset) in couplings.items():
            if not all(leader in locked for leader in leaders):
                continue
            value = sum(k * locked[leader] for leader, k in leaders.items()) + offset
            if name in locked:
                given, pattern = chosen[name] if name in chosen else (locked[name], None)
                if pattern is not None and not _WILDCARDS & set(pattern) and abs(given - value) > 1e-9:
                    raise InputError(f"{option} '{pattern}': joint '{name}' follows "
                                     f"{_leaders_text(leaders)}, which are locked, so it is held at "
                                     f"{value:.9g}, not {given:g}", option=option)
                if locked[name] != value:
                    locked[name] = value
                    changed = True
            else:
                locked[name] = value
                changed = True
    for name in locked:
        if name in couplings:
            leaders = couplings[name][0]
            free = [leader for leader in leaders if leader not in locked]
            if free:
                raise InputError(f"{option} '{chosen[name][1]}': joint '{name}' follows "
                                 f"{_leaders_text(leaders)} (a <mimic> or [[coupling]]), and "
                                 f"{', '.join(free)} is not locked; lock the joint(s) it follows instead",
                                 option=option)
    return locked


def reduce_couplings(couplings: Mapping, locked: Mapping[str, float]) -> dict:
    """Couplings that remain once ``locked`` joints are held: locked leaders move into the offset.

    Args:
        couplings: ``{joint: ({leader: multiplier}, offset)}``.
        locked: ``{joint: value}`` from :func:`resolve_locks` (followers of locked leaders included).

    Returns:
        The couplings of joints that are not locked, over leaders that are not locked.
    """
    out = {}
    for name, (leaders, offset) in couplings.items():
        if name in locked:
            continue
        free = {leader: k for leader, k in leaders.items() if leader not in locked}
        offset = offset + sum(k * locked[leader] for leader, k in leaders.items() if leader in locked)
        out[name] = (free, offset)
    return out


def model_joint_names(model, name: str) -> list[str]:
    """The Pinocchio joints that stand for URDF joint ``name``: itself, or ``name_x/_y/_z`` for a
    spherical joint (see :mod:`shapeplan.model.description`); ``[]`` when the model has none."""
    if model.existJointName(name):
        return [name]
    return [f"{name}_{axis}" for axis in "xyz" if model.existJointName(f"{name}_{axis}")]


def lock_model(model, locked: Mapping[str, float]):
    """``model`` with the ``locked`` joints held at their values, by ``pin.buildReducedModel``.

    Args:
        model: A ``pinocchio.Model`` built from the URDF (spherical joints as ``_x/_y/_z``).
        locked: ``{joint: value}`` from :func:`resolve_locks`, in [rad] or [m] (a continuous
            joint's angle; each of a spherical joint's three angles).

    Returns:
        The reduced ``pinocchio.Model`` (``model`` itself when nothing is locked).
    """
    import numpy as np
    import pinocchio as pin

    if not locked:
        return model
    q_ref = pin.neutral(model)
    ids = []
    for name, value in locked.items():
        for jname in model_joint_names(model, name):
            jid = model.getJointId(jname)
            joint = model.joints[jid]
            if joint.nq == 2 and joint.nv == 1:  # continuous: (cos, sin)
                q_ref[joint.idx_q:joint.idx_q + 2] = (np.cos(value), np.sin(value))
            else:
                q_ref[joint.idx_q] = value
            ids.append(jid)
    return pin.buildReducedModel(model, sorted(set(ids)), q_ref)


def drop_locked_actuation(description, spec, locked: Mapping[str, float]):
    """Transmissions and sidecar actuators without the locked joints, and a warning for each drop.

    A locked joint does no work, so its ``<transmission>`` is dropped; a sidecar actuator keeps
    its coefficients on the joints left free, and is dropped when none is left.

    Returns:
        ``(description, spec, warnings)``: copies without the locked joints' actuation, and one
        line per dropped element.
    """
    from dataclasses import replace

    warnings: list[str] = []
    transmissions = []
    for name in description.transmissions:
        if name in locked:
            warnings.append(f"<transmission> of joint '{name}' dropped: the joint is locked")
        else:
            transmissions.append(name)
    actuators = []
    for act in spec.actuators:
        gone = [j for j in act.joints if j in locked]
        kept = {j: c for j, c in act.joints.items() if j not in locked}
        if gone and not any(kept.values()):
            warnings.append(f"actuator '{act.name}' dropped: it acts only on locked joint(s) {', '.join(gone)}")
            continue
        if gone:
            warnings.append(f"actuator '{act.name}': its terms on locked joint(s) {', '.join(gone)} dropped")
            act = replace(act, joints=kept)
        actuators.append(act)
    if not warnings:
        return description, spec, ()
    return (replace(description, transmissions=tuple(transmissions)),
            replace(spec, actuators=tuple(actuators)), tuple(warnings))


def _leaders_text(leaders: Mapping[str, float]) -> str:
    return ", ".join(f"'{n}'" for n in leaders)
