"""The shapeplan sidecar: what URDF cannot say about a balancing robot.

A URDF describes rigid bodies and joints. Two things a balancing robot needs are
outside it: a motor whose torque acts *between two bodies* (ball and body, wheel and
body), and a rolling constraint that URDF's ``<mimic>`` cannot express because of joint
order or joint type (a continuous wheel following a prismatic base joint). Those go in an
optional TOML file beside the URDF, ``<stem>.shapeplan.toml``::

    # the link whose ground-plane position is the tracked output (optional)
    output_link = "axle"

    # a holonomic coupling: q[joint] = multiplier * q[follows] + offset  (same meaning as <mimic>)
    [[coupling]]
    joint = "wheel"
    follows = "base_x"
    multiplier = 10.0        # 1 / wheel radius [1/m]
    offset = 0.0

    # a coupling that follows several joints: q[joint] = sum_k c_k q[k] + offset, e.g. a wheel
    # joint measured relative to the body (wheel = x / r - lean)
    [[coupling]]
    joint = "wheel"
    follows = { base_x = 12.5, lean = -1.0 }

    # an actuator: its torque tau does virtual work tau * sum_j c_j dq_j
    [[actuator]]
    name = "motor"
    joints = { wheel = 1.0, lean = -1.0 }   # motor between wheel and body

    # joints held still: fnmatch patterns on joint names -> value [rad] or [m]
    [lock]
    "JRA*" = 0.0
    turret_pan = 0.3

    # a URDF rooted at its body stands on the ground; its contact is found from the collision
    # geometry, or given here (any of the three; needed when the contact geometry is a mesh)
    [ground]
    link = "left_wheel"
    radius = 0.08            # rolling radius [m]
    kind = "wheel"           # "ball" | "wheel"
    drive = "differential"   # two wheel motors: "differential" (steers, the default) | "planar"

A URDF that needs neither needs no sidecar.
"""

from __future__ import annotations

import math
import os
import re
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Mapping

from ..errors import InputError, ModelError, SpecError
from .parsed_urdf import ONE_DOF_TYPES, Description
from .locking import resolve_locks

__all__ = ["Coupling", "Actuator", "GroundSpec", "Spec", "find_spec", "load_spec", "resolve_couplings", "SPEC_SUFFIX"]

SPEC_SUFFIX = ".shapeplan.toml"


@dataclass(frozen=True)
class Coupling:
    """q[joint] = multiplier * q[follows] + offset, in [rad] or [m].

    ``follows`` is one joint name, or a mapping ``{leader: coefficient}`` for a joint that
    follows several: q[joint] = sum_k coefficient_k * q[leader_k] + offset (``multiplier``
    then stays 1.0 and is not applied).
    """

    joint: str
    follows: str | Mapping[str, float]
    multiplier: float = 1.0
    offset: float = 0.0

    @property
    def leaders(self) -> dict[str, float]:
        """``{leader: multiplier}``: the joints this one follows and their coefficients."""
        if isinstance(self.follows, str):
            return {self.follows: self.multiplier}
        return dict(self.follows)


@dataclass(frozen=True)
class Actuator:
    """An input whose generalized force over joint velocities is ``joints`` (coefficients).

    ``joints = {"wheel": 1.0, "lean": -1.0}`` is a motor whose stator is the body (joint
    ``lean``) and whose rotor is the wheel (joint ``wheel``): it does work
    tau * (dq_wheel - dq_lean).
    """

    name: str
    joints: dict[str, float]


#: How two wheel motors may drive the robot (``[ground] drive``).
DRIVES = ("differential", "planar")
#: Kinds of ground contact a ``[ground]`` table may name.
GROUND_KINDS = ("ball", "wheel")


@dataclass(frozen=True)
class GroundSpec:
    """``[ground]``: the ground contact of a URDF rooted at its body (any field may be ``None``).

    Attributes:
        link: Link that touches the ground (the ball, or one wheel of the axle).
        radius: Rolling radius [m], > 0.
        kind: ``"ball"`` or ``"wheel"``.
        drive: For two wheels with a motor each: ``"differential"`` (they steer: the robot moves
            in the plane, :mod:`shapeplan.model.differential`) or ``"planar"`` (they act as one,
            along the heading); ``None``: differential.
        path: The sidecar it came from (for messages).
    """

    link: str | None = None
    radius: float | None = None
    kind: str | None = None
    drive: str | None = None
    path: Path | None = None


@dataclass(frozen=True)
class Spec:
    """A parsed and validated sidecar."""

    path: Path | None = None
    output_link: str | None = None
    couplings: tuple[Coupling, ...] = field(default=())
    actuators: tuple[Actuator, ...] = field(default=())
    #: ``[ground]``: the contact of a free-root URDF, or ``None`` (found from the collisions).
    ground: GroundSpec | None = None
    #: ``[lock]``: joint-name pattern -> value held [rad] or [m] (see :mod:`shapeplan.model.locking`).
    locks: dict[str, float] = field(default_factory=dict)


# --------------------------------------------------------------------------------------
# Finding, reading and validating a sidecar
# --------------------------------------------------------------------------------------

_TOP_KEYS = ("output_link", "coupling", "actuator", "ground", "lock")
_COUPLING_KEYS = ("joint", "follows", "multiplier", "offset")
_ACTUATOR_KEYS = ("name", "joints")


def find_spec(urdf_path: str | os.PathLike) -> Path | None:
    """The sidecar ``<stem>.shapeplan.toml`` beside ``urdf_path``, or ``None`` if there is none.

    ``stem`` is the URDF file name without its ``.urdf`` suffix (``ballbot.urdf`` ->
    ``ballbot.shapeplan.toml``).
    """
    urdf = Path(urdf_path)
    name = urdf.name
    stem = name[: -len(".urdf")] if name.lower().endswith(".urdf") else urdf.stem
    candidate = urdf.with_name(stem + SPEC_SUFFIX)
    return candidate if candidate.is_file() else None


class _Checker:
    """Context of one sidecar validation, for messages."""

    def __init__(self, path: Path, description: Description, text: str):
        self.path = path
        self.d = description
        self.text = text
        self.urdf = description.path.name if description.path is not None else f"robot '{description.name}'"

    def error(self, message: str, element: str | None = None, line: int | None = None) -> SpecError:
        if element and not message.startswith(element):
            message = f"{element}: {message}"
        return SpecError(message, path=self.path, element=element, line=line)

    def header_line(self, table: str, index: int) -> int | None:
        """1-based line of the ``index``-th ``[[table]]`` header (None for inline arrays)."""
        pattern = re.compile(r"^[ \t]*\[\[[ \t]*" + re.escape(table) + r"[ \t]*\]\]", re.MULTILINE)
        starts = [m.start() for m in pattern.finditer(self.text)]
        return self.text.count("\n", 0, starts[index]) + 1 if index < len(starts) else None

    def keys(self, table: dict, allowed: tuple[str, ...], element: str, line: int | None) -> None:
        unknown = [k for k in table if k not in allowed]
        if unknown:
            raise self.error(f"unknown key '{unknown[0]}'; allowed keys are: {', '.join(allowed)}",
                             element, line)

    def string(self, table: dict, key: str, element: str, line: int | None) -> str:
        if key not in table:
            raise self.error(f"missing '{key}' (a string)", element, line)
        value = table[key]
        if not isinstance(value, str) or not value:
            raise self.error(f"'{key}' must be a non-empty string, got {value!r}", element, line)
        return value

    def number(self, value, what: str, element: str, line: int | None) -> float:
        # bool is an int subclass: "multiplier = true" is a type error, not 1.0.
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.error(f"{what} must be a number, got {value!r}", element, line)
        if not math.isfinite(value):
            raise self.error(f"{what} must be finite, got {value!r}", element, line)
        return float(value)

    def joint(self, name: str, role: str, element: str, line: int | None, what: str) -> None:
        """Check that joint ``name`` exists and is 1-DoF; ``what`` says who needs it to be."""
        joints = self.d.joints
        if name not in joints:
            options = [j.name for j in joints.values() if j.type in ONE_DOF_TYPES]
            raise self.error(f"{element} {role} '{name}', which is not in {self.urdf}; "
                             f"1-DoF joints are: {', '.join(options) or '(none)'}", element, line)
        if joints[name].type not in ONE_DOF_TYPES:
            raise self.error(f"{element} {role} '{name}', which is a {joints[name].type} joint; "
                             f"{what} must be 1-DoF ({', '.join(ONE_DOF_TYPES)})", element, line)


def load_spec(path: str | os.PathLike, description: Description) -> Spec:
    """Read the sidecar at ``path`` and validate it against ``description``.

    Raises:
        SpecError: On TOML syntax errors (with the line), unknown or mistyped keys, and any
            entry inconsistent with the URDF; the message names the sidecar and the entry.
    """
    file = Path(path)
    if not file.is_file():
        raise SpecError("sidecar file does not exist" if not file.exists() else "is not a file", path=file)
    try:
        text = file.read_bytes().decode("utf-8")
    except OSError as exc:
        raise SpecError(f"cannot be read: {exc.strerror or exc}", path=file) from None
    except UnicodeDecodeError as exc:
        raise SpecError(f"is not UTF-8 text (byte {exc.start})", path=file) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        m = re.search(r"\(at line (\d+), column (\d+)\)", str(exc))
        raise SpecError(f"TOML syntax error: {exc}", path=file,
                        line=int(m.group(1)) if m else None) from None
    c = _Checker(file, description, text)
    unknown = [k for k in data if k not in _TOP_KEYS]
    if unknown:
        raise c.error(f"unknown top-level key '{unknown[0]}'; allowed keys are: {', '.join(_TOP_KEYS)}")

    output_link = data.get("output_link")
    if output_link is not None:
        m = re.search(r"^[ \t]*output_link[ \t]*=", text, re.MULTILINE)
        line = text.count("\n", 0, m.start()) + 1 if m else None
        if not isinstance(output_link, str):
            raise c.error(f"output_link must be a string, got {output_link!r}", "output_link", line)
        if output_link not in description.links:
            raise c.error(f"output_link '{output_link}' is not a link of {c.urdf}; links are: "
                          f"{', '.join(description.links)}", "output_link", line)

    couplings = tuple(_read_coupling(c, i, entry) for i, entry in enumerate(_tables(c, data, "coupling")))
    _check_couplings(c, couplings)
    actuators = tuple(_read_actuator(c, i, entry) for i, entry in enumerate(_tables(c, data, "actuator")))
    seen: dict[str, int] = {}
    for i, a in enumerate(actuators):
        if a.name in seen:
            raise c.error(f"duplicate actuator name '{a.name}' (also entry #{seen[a.name] + 1})",
                          f"actuator '{a.name}'", c.header_line("actuator", i))
        seen[a.name] = i
    spec = Spec(path=file, output_link=output_link, couplings=couplings, actuators=actuators)
    resolved = resolve_couplings(description, spec)  # rejects cycles through <mimic> and couplings together
    locks = _read_locks(c, data.get("lock"), resolved)
    if locks:
        spec = Spec(path=file, output_link=output_link, couplings=couplings, actuators=actuators, locks=locks)
    ground = _read_ground(c, data.get("ground"))
    if ground is not None:
        spec = replace(spec, ground=ground)
    return spec


def _read_ground(c: _Checker, table) -> GroundSpec | None:
    """``[ground]``: any of ``link`` (a link of the URDF), ``radius`` [m] > 0, ``kind`` ball | wheel, ``drive``."""
    if table is None:
        return None
    m = re.search(r"^[ \t]*\[[ \t]*ground[ \t]*\]", c.text, re.MULTILINE)
    line = c.text.count("\n", 0, m.start()) + 1 if m else None
    if not isinstance(table, dict):
        raise c.error(f"'ground' must be a table with any of link, radius, kind, got {table!r}", "[ground]", line)
    c.keys(table, ("link", "radius", "kind", "drive"), "[ground]", line)
    link = c.string(table, "link", "[ground]", line) if "link" in table else None
    if link is not None and link not in c.d.links:
        raise c.error(f"link '{link}' is not a link of {c.urdf}; links are: {', '.join(c.d.links)}",
                      "[ground] link", line)
    radius = c.number(table["radius"], "radius", "[ground] radius", line) if "radius" in table else None
    if radius is not None and not radius > 0.0:
        raise c.error(f"radius must be positive [m], got {radius:g}", "[ground] radius", line)
    kind = table.get("kind")
    if kind is not None and kind not in GROUND_KINDS:
        raise c.error(f"kind must be one of {', '.join(repr(k) for k in GROUND_KINDS)}, got {kind!r}",
                      "[ground] kind", line)
    drive = table.get("drive")
    if drive is not None and drive not in DRIVES:
        raise c.error(f"drive must be one of {', '.join(repr(k) for k in DRIVES)}, got {drive!r}",
                      "[ground] drive", line)
    return GroundSpec(link=link, radius=radius, kind=kind, drive=drive, path=c.path)


def _read_locks(c: _Checker, table, couplings: dict) -> dict[str, float]:
    """``[lock]``: ``"pattern" = value``; every pattern must lock a joint of the URDF."""
    if table is None:
        return {}
    m = re.search(r"^[ \t]*\[[ \t]*lock[ \t]*\]", c.text, re.MULTILINE)
    line = c.text.count("\n", 0, m.start()) + 1 if m else None
    if not isinstance(table, dict):
        raise c.error(f"'lock' must be a table of joint pattern = value, got {table!r}", "[lock]", line)
    locks = {pattern: c.number(value, f"value of '{pattern}' (the joint position in rad or m)", "[lock]", line)
             for pattern, value in table.items()}
    try:
        resolve_locks(c.d, locks, couplings=couplings, option="[lock]")
    except InputError as exc:
        raise c.error(str(exc), "[lock]", line) from None
    return locks


def _tables(c: _Checker, data: dict, key: str) -> list[dict]:
    value = data.get(key, [])
    if not isinstance(value, list) or not all(isinstance(t, dict) for t in value):
        raise c.error(f"'{key}' must be an array of tables: write each entry under [[{key}]]")
    return value


def _read_coupling(c: _Checker, i: int, entry: dict) -> Coupling:
    line = c.header_line("coupling", i)
    element = f"coupling #{i + 1}"
    if isinstance(entry.get("joint"), str):
        element += f" (joint '{entry['joint']}')"
    c.keys(entry, _COUPLING_KEYS, element, line)
    joint = c.string(entry, "joint", element, line)
    if isinstance(entry.get("follows"), dict):
        offset = c.number(entry.get("offset", 0.0), "offset", element, line)
        c.joint(joint, "names joint", element, line, "a coupled joint")
        return _read_several_leaders(c, entry, joint, offset, element, line)
    if "follows" in entry and not isinstance(entry["follows"], str):
        raise c.error(f"'follows' must be a joint name or a table {{ joint = coefficient }}, "
                      f"got {entry['follows']!r}", element, line)
    follows = c.string(entry, "follows", element, line)
    multiplier = c.number(entry.get("multiplier", 1.0), "multiplier", element, line)
    offset = c.number(entry.get("offset", 0.0), "offset", element, line)
    if multiplier == 0.0:
        raise c.error("multiplier is 0: that fixes the joint, it does not couple it "
                      "(make the joint fixed in the URDF instead)", element, line)
    if joint == follows:
        raise c.error(f"joint '{joint}' follows itself", element, line)
    c.joint(joint, "names joint", element, line, "a coupled joint")
    c.joint(follows, "follows joint", element, line, "the joint it follows")
    return Coupling(joint=joint, follows=follows, multiplier=multiplier, offset=offset)


def _read_several_leaders(c: _Checker, entry: dict, joint: str, offset: float, element: str,
                          line: int | None) -> Coupling:
    """``follows = { base_x = 12.5, lean = -1.0 }``: q[joint] = sum of coefficient * q[leader] + offset."""
    if "multiplier" in entry:
        raise c.error("'multiplier' does not go with a table 'follows'; the table's values are the "
                      "multipliers (follows = { base_x = 12.5, lean = -1.0 })", element, line)
    follows = entry["follows"]
    if not follows:
        raise c.error("'follows' is an empty table; name at least one joint", element, line)
    leaders: dict[str, float] = {}
    for name, coefficient in follows.items():
        if name == joint:
            raise c.error(f"joint '{joint}' follows itself", element, line)
        c.joint(name, "follows joint", element, line, "a joint it follows")
        leaders[name] = c.number(coefficient, f"coefficient of joint '{name}' in 'follows'", element, line)
    if not any(leaders.values()):
        raise c.error("all coefficients in 'follows' are 0: that fixes the joint, it does not couple it "
                      "(lock it, or make it fixed in the URDF)", element, line)
    return Coupling(joint=joint, follows=leaders, offset=offset)


def _check_couplings(c: _Checker, couplings: tuple[Coupling, ...]) -> None:
    first: dict[str, int] = {}
    for i, cp in enumerate(couplings):
        element = f"coupling #{i + 1} (joint '{cp.joint}')"
        line = c.header_line("coupling", i)
        if cp.joint in first:
            raise c.error(f"joint '{cp.joint}' is coupled twice (also coupling #{first[cp.joint] + 1})",
                          element, line)
        first[cp.joint] = i
        mimic = c.d.joints[cp.joint].mimic
        if mimic is not None:
            raise c.error(f"joint '{cp.joint}' already has <mimic joint='{mimic.joint}'> in {c.urdf}; "
                          "couple it in one place only", element, line)


def _read_actuator(c: _Checker, i: int, entry: dict) -> Actuator:
    line = c.header_line("actuator", i)
    element = f"actuator #{i + 1}"
    if isinstance(entry.get("name"), str) and entry["name"]:
        element = f"actuator '{entry['name']}'"
    c.keys(entry, _ACTUATOR_KEYS, element, line)
    name = c.string(entry, "name", element, line)
    joints = entry.get("joints")
    if joints is None:
        raise c.error("missing 'joints' (a table joint = coefficient, e.g. { wheel = 1.0, lean = -1.0 })",
                      element, line)
    if not isinstance(joints, dict):
        raise c.error(f"'joints' must be a table joint = coefficient, got {joints!r}", element, line)
    if not joints:
        raise c.error("has no joints", element, line)
    coefficients: dict[str, float] = {}
    for jname, coef in joints.items():
        c.joint(jname, "names joint", element, line, "an actuated joint")
        coefficients[jname] = c.number(coef, f"coefficient of joint '{jname}'", element, line)
    if not any(coefficients.values()):
        raise c.error("all its joint coefficients are 0: it does no work", element, line)
    return Actuator(name=name, joints=coefficients)


def resolve_couplings(description: Description, spec: Spec | None = None) -> dict[str, tuple[dict[str, float], float]]:
    """Every dependent joint, expressed in independent ones.

    Combines the URDF's ``<mimic>`` elements and the sidecar's couplings (both mean
    ``q[joint] = sum_k multiplier_k * q[leader_k] + offset``) and resolves chains: if A
    follows B with ``(k1, o1)`` and B follows C with ``(k2, o2)``, A follows C with
    ``(k1 * k2, k1 * o2 + o1)``; a joint following several leaders sums their expansions.

    Returns:
        ``{dependent: ({independent: multiplier}, offset)}``, in URDF joint order then
        sidecar order; ``offset`` in [rad] or [m], each multiplier in the ratio of the units.
        Leaders whose multipliers cancel along different chains are kept with 0.0.

    Raises:
        SpecError: A joint is coupled twice (including mimic plus coupling), or names an
            unknown joint, or the couplings form a cycle (the message names the joints).
        ModelError: A cycle made of ``<mimic>`` elements alone (only for a ``Description``
            not made by :func:`~shapeplan.model.description.parse_urdf`, which rejects it).
    """
    path = spec.path if spec is not None else None
    edges: dict[str, tuple[dict[str, float], float, bool]] = {}  # joint -> (leaders, offset, from_sidecar)
    for j in description.joints.values():
        if j.mimic is not None:
            edges[j.name] = ({j.mimic.joint: j.mimic.multiplier}, j.mimic.offset, False)
    for cp in spec.couplings if spec is not None else ():
        for name in (cp.joint, *cp.leaders):
            if name not in description.joints:
                raise SpecError(f"coupling names joint '{name}', which is not in the URDF",
                                path=path, element=f"coupling (joint '{cp.joint}')")
        if cp.joint in edges:
            how = "has a <mimic> in the URDF" if not edges[cp.joint][2] else "is coupled twice"
            raise SpecError(f"joint '{cp.joint}' {how}; couple it in one place only",
                            path=path, element=f"coupling (joint '{cp.joint}')")
        edges[cp.joint] = (cp.leaders, cp.offset, True)

    resolved: dict[str, tuple[dict[str, float], float]] = {}

    def expand(name: str, chain: list[str]) -> tuple[dict[str, float], float]:
        if name in resolved:
            return resolved[name]
        leaders, offset, _ = edges[name]
        total: dict[str, float] = {}
        for leader, k in leaders.items():
            if leader in chain or leader == name:
                loop = (chain + [name])[(chain + [name]).index(leader):]
                text = " -> ".join(loop + [leader])
                if any(edges[n][2] for n in loop):
                    raise SpecError(f"couplings form a cycle: {text} (each follows the next)",
                                    path=path, element=f"joint '{leader}'")
                raise ModelError(f"<mimic> elements form a cycle: {text}", path=description.path,
                                 element=f"joint '{leader}'")
            if leader in edges:
                sub, sub_offset = expand(leader, chain + [name])
                for independent, ks in sub.items():
                    total[independent] = total.get(independent, 0.0) + k * ks
                offset += k * sub_offset
            else:
                total[leader] = total.get(leader, 0.0) + k
        resolved[name] = (total, offset)
        return resolved[name]

    for start in edges:
        expand(start, [])
    return {name: resolved[name] for name in edges}
