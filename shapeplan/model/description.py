"""What a URDF (plus optional sidecar) says, read and validated before Pinocchio sees it.

Pinocchio turns most structural URDF errors into one opaque ``ValueError`` (the reason
goes to file descriptor 2) and loads others silently (zero mass, missing inertia).
This module reads the file with :mod:`xml.etree.ElementTree`, checks everything shapeplan
relies on, and raises :class:`~shapeplan.errors.ModelError` naming the file, line and
element at fault.

Published files follow conventions urdfdom (inside Pinocchio) refuses or misreads. Each is
accepted with one warning line (:attr:`Description.warnings`) naming the element and what
was assumed, and the text handed to Pinocchio (:attr:`Description.xml`) is normalised from
the parsed tree:

- ``spherical`` joints (pybullet; Drake's ``ball``): replaced by three revolute joints ``<joint>_x``,
  ``<joint>_y``, ``<joint>_z`` about x, y, z (intrinsic x-y-z angles) through massless links
  ``<joint>_link_x``, ``<joint>_link_y``; :attr:`Description.joints` keeps the declared
  ``spherical`` type;
- a root link written with mass 0 and a non-zero inertia (pybullet's static base), or such a
  link on a fixed joint (feet, sensor frames): a massless frame;
- ``prismatic``/``revolute`` joints without ``<limit>`` (Drake): unbounded and without a
  motor; ``<limit>`` without ``effort`` or ``velocity``, or with negative values (``-1``):
  no effort limit, so no motor unless the joint is named (``--actuated``, a transmission,
  the sidecar);
- a link of negligible mass (below :data:`NEGLIGIBLE_MASS_RATIO` of the total) whose inertia
  is not positive semi-definite (sensor links): massless;
- a default XML namespace on ``<robot>`` (Drake's ``xmlns="http://drake.mit.edu"``): ignored;
- an empty ``<robot name="">`` (pybullet): the file's stem;
- an effort of float max (``3.4028235e+38``, several exporters' "no limit"): a motor without a
  torque limit;
- a ``<plane>`` collision (a floor written into the file): ignored;
- an ``rpy`` angle within :data:`ROUNDED_ANGLE_TOL` of a non-zero multiple of pi/2 (``1.5708``,
  ``3.1416``, as CAD exporters round them): that multiple, exactly.

Unnamed visual ``<material>`` elements (Drake) are given a name in the text for Pinocchio,
without a warning: urdfdom would drop those visuals, and colours change no dynamics.

What leaves the model ambiguous (a duplicate joint name, a missing parent, a loop) is an
error naming the culprit.

The dataclasses below are the contract between parsing and :mod:`shapeplan.model.system`.
"""

from __future__ import annotations

import copy
import math
import os
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from xml.parsers import expat

import numpy as np

from ..errors import ModelError

__all__ = [
    "Inertial",
    "Link",
    "Mimic",
    "Joint",
    "Description",
    "MOVABLE_TYPES",
    "JOINT_TYPES",
    "ONE_DOF_TYPES",
    "parse_urdf",
    "read_description",
]

#: Joint types of the URDF specification, and pybullet's ``spherical``.
JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar", "spherical")
#: Joint types with at least one degree of freedom.
MOVABLE_TYPES = ("revolute", "continuous", "prismatic", "floating", "planar", "spherical")
#: A link lighter than this fraction of the robot's total mass, with an invalid inertia, is massless
#: (a 1e-5 kg sensor link on a robot of 1 kg or more; dropping it changes M by at most this fraction).
NEGLIGIBLE_MASS_RATIO = 1e-5
#: Position limit written into the XML for Pinocchio for a joint declared without one [rad or m].
UNBOUNDED_LIMIT = 1e6


@dataclass(frozen=True)
class Inertial:
    """Mass properties of a link.

    Attributes:
        mass: Mass in [kg], > 0.
        com: Centre of mass in the link frame, shape (3,), in [m].
        inertia: Rotational inertia about the centre of mass, in the inertial frame
            (``<inertial><origin rpy>``), shape (3, 3), symmetric positive definite, in [kg m^2].
        rpy: Orientation of the inertial frame in the link frame, shape (3,), in [rad].
    """

    mass: float
    com: np.ndarray
    inertia: np.ndarray
    rpy: np.ndarray


@dataclass(frozen=True)
class Link:
    """A URDF link. ``inertial`` is ``None`` for a massless frame (no ``<inertial>``)."""

    name: str
    inertial: Inertial | None
    line: int | None = None


@dataclass(frozen=True)
class Mimic:
    """``<mimic joint multiplier offset>``: q_this = multiplier * q_joint + offset."""

    joint: str
    multiplier: float = 1.0
    offset: float = 0.0


@dataclass(frozen=True)
class Joint:
    """A URDF joint.

    Attributes:
        name: Joint name.
        type: One of :data:`JOINT_TYPES`.
        parent, child: Link names.
        axis: Unit axis in the joint frame, shape (3,) (``(1, 0, 0)`` when absent).
        xyz, rpy: Joint origin in the parent link frame, in [m] and [rad].
        effort: ``<limit effort>`` in [N] or [N m]; ``None`` when the file gives none (no
            ``<limit>``, no ``effort``, or a negative one).
        lower, upper: Position limits in [rad] or [m]; ``None`` when absent (unbounded).
        mimic: The ``<mimic>`` element, or ``None``.
        line: 1-based line number of the ``<joint>`` element.
    """

    name: str
    type: str
    parent: str
    child: str
    axis: np.ndarray
    xyz: np.ndarray
    rpy: np.ndarray
    effort: float | None = None
    lower: float | None = None
    upper: float | None = None
    mimic: Mimic | None = None
    line: int | None = None

    @property
    def movable(self) -> bool:
        return self.type in MOVABLE_TYPES


@dataclass(frozen=True)
class Description:
    """A validated URDF.

    Attributes:
        path: The file read (``None`` for a string).
        name: ``<robot name>``.
        links: Links by name, in file order.
        joints: Joints by name, in file order.
        root: Name of the root link.
        transmissions: Names of the joints named in ``<transmission>`` elements, in file order.
        xml: The URDF text Pinocchio gets (``buildModelFromXML``): the text as read when it
            needs no normalisation, else the parsed tree with the conventions above resolved.
        source_xml: The URDF text as read (the declared tree, ``spherical`` joints included).
        warnings: One line per convention accepted (see the module docstring).
    """

    path: Path | None
    name: str
    links: dict[str, Link]
    joints: dict[str, Joint]
    root: str
    transmissions: tuple[str, ...] = field(default=())
    xml: str = ""
    source_xml: str = ""
    warnings: tuple[str, ...] = field(default=())

    def movable_joints(self) -> list[Joint]:
        """Movable joints in file order."""
        return [j for j in self.joints.values() if j.movable]


# --------------------------------------------------------------------------------------
# Parsing and validation
# --------------------------------------------------------------------------------------

#: Joint types with exactly one degree of freedom (the ones a <mimic> or coupling may relate).
ONE_DOF_TYPES = ("revolute", "continuous", "prismatic")
#: Joint types for which urdfdom reads <axis> (it ignores it on fixed and floating joints).
_AXIS_TYPES = ("revolute", "continuous", "prismatic", "planar")
#: Rounding tolerance on a negative principal moment of inertia, relative to the largest.
INERTIA_RTOL = 1e-9
#: Absolute rounding tolerance on a principal moment [kg m^2] (files print 1e-35 for zero).
INERTIA_ATOL = 1e-15

#: Drake's URDF extensions that add joints or constraints: ignoring them would change the robot.
_DRAKE_KINEMATICS = {
    "drake:joint": "a planar or ball joint between two links",
    "drake:ball_constraint": "a loop-closing ball constraint",
    "drake:linear_bushing_rpy": "a force element between two frames",
}

# A decimal number as urdfdom reads it; Python's float() also takes "1_0", "inf", "nan".
_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")


class _Reader:
    """State of one parse: where we are, for messages."""

    def __init__(self, path: Path | None, lines: dict):
        self.path = path
        self.lines = lines
        self.label = path.name if path is not None else "<string>"
        #: One line per convention accepted.
        self.warnings: list[str] = []
        #: Changes to the tree for the text Pinocchio gets, applied once validation is done.
        self.edits: list = []

    def warn(self, who: str, el: ET.Element | None, message: str) -> None:
        line = self.lines.get(el) if el is not None else None
        self.warnings.append(f"{who}{f' (line {line})' if line else ''}: {message}")

    def error(self, message: str, el: ET.Element | None = None, element: str | None = None) -> ModelError:
        line = self.lines.get(el) if el is not None else None
        if element and not message.startswith(element):
            message = f"{element}: {message}"
        return ModelError(message, path=self.path, element=element, line=line)

    def number(self, el: ET.Element, attr: str, element: str, *, default: float | None = None) -> float:
        text = el.get(attr)
        if text is None:
            if default is None:
                raise self.error(f"<{el.tag}> has no '{attr}' attribute", el, element)
            return default
        return self._to_float(text.strip(), f'<{el.tag} {attr}="{text}">', el, element)

    def vector(self, el: ET.Element | None, attr: str, element: str, default=(0.0, 0.0, 0.0)) -> np.ndarray:
        if el is None or el.get(attr) is None:
            return np.array(default, dtype=float)
        text = el.get(attr)
        parts = text.split()
        what = f'<{el.tag} {attr}="{text}">'
        if len(parts) != 3:
            raise self.error(f"{what} must have 3 numbers, got {len(parts)}", el, element)
        return np.array([self._to_float(p, what, el, element) for p in parts])

    def _to_float(self, text: str, what: str, el: ET.Element, element: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = None
        if value is not None and math.isfinite(value) and _NUMBER.fullmatch(text):
            return value
        if value is not None and not math.isfinite(value):  # "inf", "nan", also "1e400"
            raise self.error(f"{what} is not finite ('{text}')", el, element)
        raise self.error(f"{what} is not a number ('{text}')", el, element)


def _load_text(source, path) -> tuple[bytes, Path | None]:
    """The bytes to parse and the file they came from."""
    if isinstance(source, bytes):
        return source, (Path(path) if path is not None else None)
    if isinstance(source, str) and (path is not None or source.lstrip().startswith("<")
                                    or "\n" in source or not source.strip()):
        try:
            return source.encode("utf-8"), (Path(path) if path is not None else None)
        except UnicodeEncodeError as exc:
            raise ModelError(f"URDF text cannot be encoded as UTF-8: {exc}", path=path) from None
    if not isinstance(source, (str, os.PathLike)):
        raise TypeError(f"parse_urdf() takes a path or URDF text, not {type(source).__name__}")
    file = Path(source)
    try:
        if not file.exists():
            raise ModelError("file does not exist", path=file)
        if file.is_dir():
            raise ModelError("is a directory, not a URDF file", path=file)
        return file.read_bytes(), file
    except OSError as exc:
        raise ModelError(f"cannot be read: {exc.strerror or exc}", path=file) from None


def _parse_xml(data: bytes, path: Path | None) -> tuple[ET.Element, dict]:
    """ElementTree from expat, with the 1-based line of every element (ElementTree drops it)."""
    builder = ET.TreeBuilder()
    lines: dict = {}
    parser = expat.ParserCreate()
    parser.buffer_text = True

    def start(tag, attrs):
        lines[builder.start(tag, attrs)] = parser.CurrentLineNumber

    parser.StartElementHandler = start
    parser.EndElementHandler = builder.end
    parser.CharacterDataHandler = builder.data
    try:
        parser.Parse(data, True)
    except expat.ExpatError as exc:
        raise ModelError(f"not well-formed XML: {expat.ErrorString(exc.code)} "
                         f"(line {exc.lineno}, column {exc.offset + 1})",
                         path=path, line=exc.lineno) from None
    return builder.close(), lines


def parse_urdf(source: str | bytes | os.PathLike, *, path: str | os.PathLike | None = None) -> Description:
    """Read and validate a URDF.

    Args:
        source: A path to a ``.urdf`` file, or the URDF text itself: bytes, or a string
            that starts with ``<``, spans several lines, or is blank.
        path: The file name to use in messages; when given, a string ``source`` is
            always taken as text.

    Returns:
        The validated :class:`Description`; ``source_xml`` is the text as read, ``xml`` the
        text for Pinocchio.

    Raises:
        ModelError: On any problem with the file or its content (never another exception
            for any file content); the message names the file, line and element.
    """
    data, file = _load_text(source, path)
    if not data.strip():
        raise ModelError("file is empty" if file is not None else "URDF text is empty", path=file)
    root, lines = _parse_xml(data, file)
    try:
        xml = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ModelError(f"is not UTF-8 text (byte {exc.start})", path=file) from None
    r = _Reader(file, lines)
    return _validate(root, r, xml)


def read_description(path: str | os.PathLike) -> Description:
    """Read and validate the URDF file at ``path`` (see :func:`parse_urdf`)."""
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"read_description() takes a path, not {type(path).__name__}")
    return parse_urdf(Path(path))


def _validate(root: ET.Element, r: _Reader, xml: str) -> Description:
    if root.tag != "robot":
        raise r.error(f"root element is <{root.tag}>, expected <robot>", root)
    for el in root.iter():
        if el.tag.startswith("xacro:"):
            raise r.error(f"contains <{el.tag}>: this is a xacro file; expand it first "
                          f"(xacro {r.label} > robot.urdf)", el)
    for el in root.iter():
        if el.tag in _DRAKE_KINEMATICS:
            raise r.error(f"<{el.tag} name=\"{el.get('name', '')}\"> is a Drake extension that changes the "
                          f"kinematics ({_DRAKE_KINEMATICS[el.tag]}); shapeplan and urdfdom do not read it: write it "
                          "as URDF <joint> elements, or remove it", el)
    robot_name = root.get("name")
    if robot_name is None:
        raise r.error("<robot> has no 'name' attribute (urdfdom requires one)", root)
    if not robot_name.strip():
        robot_name = r.path.name.split(".")[0] if r.path is not None else "robot"
        r.warn("<robot>", root, f"empty name: called '{robot_name}' after the file")
    _name_visual_materials(root, r)

    namespace = root.get("xmlns")
    if namespace is not None:
        r.warn("<robot>", root, f'default XML namespace xmlns="{namespace}" ignored (read as plain URDF)')
        r.edits.append(lambda: root.attrib.pop("xmlns"))
    rounded = _snap_rounded_angles(root, r)
    if rounded:  # what later readers of the declared tree (the ground model) see is the snapped text
        xml = '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
        r.edits.append(lambda: None)
    links, questionable = _read_links(root, r)
    joints = _read_joints(root, r, links)
    _say_joint_dynamics(root, r)
    joints = _plugin_wheel_torques(root, r, joints)
    root_link = _check_tree(root, r, links, joints)
    _settle_questionable_inertials(root, r, links, joints, questionable, root_link)
    _check_mimics(r, joints)
    transmissions = _read_transmissions(root, r, joints)
    if not any(j.movable for j in joints.values()):
        raise r.error(f"robot '{robot_name}' has no movable joint: nothing to plan", root)
    _expand_spherical(root, r, links, joints)
    normalized = xml
    if r.edits:
        for edit in r.edits:
            edit()
        ET.indent(root, space="  ")
        normalized = '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
    return Description(path=r.path, name=robot_name, links=links, joints=joints, root=root_link,
                       transmissions=transmissions, xml=normalized, source_xml=xml,
                       warnings=tuple(r.warnings))


def _snap_rounded_angles(root: ET.Element, r: _Reader) -> int:
    """Angles within :data:`ROUNDED_ANGLE_TOL` of a non-zero multiple of pi/2 are that multiple; returns how many.

    CAD exporters and hand-written files write ``1.5708``, ``3.1416``, ``-1.5708`` (and ``1.57``,
    ``3.14``) for pi/2 and pi. Taken literally, two wheels meant to share an axle are microradians
    apart, a rail tilts and a wheel's inertia is turned off its spin axis: residues that change
    the robot's structure (a ground coordinate the inertia depends on) while no real robot has
    them. One warning names the origins corrected and the largest correction.
    """
    quarter = 0.5 * math.pi
    owners, largest, count = [], 0.0, 0
    places = [(f"joint '{el.get('name')}'", el.find("origin")) for el in root.findall("joint")]
    for link in root.findall("link"):
        for part in ("inertial", "visual", "collision"):
            places.extend((f"link '{link.get('name')}' ({part})", item.find("origin")) for item in link.findall(part))
    for owner, origin in places:
        text = origin.get("rpy") if origin is not None else None
        if text is None:
            continue
        try:
            values = [float(v) for v in text.split()]
        except ValueError:
            continue  # the reader names the bad number
        snapped = list(values)
        for k, v in enumerate(values):
            turns = round(v / quarter) if math.isfinite(v) else 0
            if turns != 0 and 0.0 < abs(v - turns * quarter) <= ROUNDED_ANGLE_TOL:
                snapped[k] = turns * quarter
                largest = max(largest, abs(v - turns * quarter))
                count += 1
        if snapped != values:
            origin.set("rpy", " ".join(repr(v) for v in snapped))
            owners.append(owner)
    if owners:
        named = ", ".join(dict.fromkeys(owners[:6])) + (f" and {len(owners) - 6} more" if len(owners) > 6 else "")
        r.warnings.append(f"{count} angle(s) within {ROUNDED_ANGLE_TOL:g} rad of a multiple of pi/2 (rounded as "
                          f"exporters write them: 1.5708, 3.1416, -1.5708) read as exact, the largest correction "
                          f"{largest:.2g} rad: {named}")
    return count


def _say_joint_dynamics(root: ET.Element, r: _Reader) -> None:
    """One warning for the file's ``<dynamics damping friction>``: neither the planner nor the simulator models them."""
    named = []
    for el in root.findall("joint"):
        dyn = el.find("dynamics")
        if dyn is None:
            continue
        values = {}
        for attr in ("damping", "friction"):
            try:
                values[attr] = float(dyn.get(attr, "0") or 0)
            except ValueError:
                values[attr] = math.nan
        if any(v != 0 for v in values.values()):
            named.append(f"'{el.get('name')}'")
    if named:
        from ..formatting import listing

        r.warnings.append(f"joint(s) {listing(named)}: <dynamics damping friction> ignored: neither the planner nor "
                          "the simulator models joint damping or friction (a motor's friction shows as model error, "
                          "which the integral action of the tracking loop absorbs)")


#: Gazebo plugin parameters that give a wheel motor's torque [N m] (gazebo_ros_diff_drive, ROS 2 and ROS 1).
_PLUGIN_TORQUE_TAGS = ("maxwheeltorque", "wheeltorque", "torque")
#: Gazebo plugin parameters that name the wheel joints they drive.
_PLUGIN_JOINT_TAGS = ("leftjoint", "rightjoint", "joint")


def _plugin_wheel_torques(root: ET.Element, r: _Reader, joints: dict) -> dict:
    """Wheel joints without ``<limit effort>`` take a Gazebo drive plugin's wheel torque as their effort limit, saying so."""
    from dataclasses import replace

    def tag(el) -> str:
        return el.tag.lower().replace("_", "") if isinstance(el.tag, str) else ""

    for plugin in root.iter("plugin"):
        torque = next(((el.tag, (el.text or "").strip()) for el in plugin if tag(el) in _PLUGIN_TORQUE_TAGS), None)
        if torque is None:
            continue
        try:
            value = float(torque[1])
        except ValueError:
            continue
        if not (math.isfinite(value) and value > 0):
            continue
        for el in plugin:
            name = (el.text or "").strip()
            if tag(el) in _PLUGIN_JOINT_TAGS and name in joints and joints[name].effort is None:
                joints[name] = replace(joints[name], effort=value)
                r.warn(f"joint '{name}'", el, f"no <limit effort>; the <gazebo> plugin '{plugin.get('name', '')}' "
                       f"says <{torque[0]}>{torque[1]}</{torque[0]}>: taken as its effort limit [N m]")
    return joints


class _Questionable(Exception):
    """An <inertial> that is an error unless its link turns out to be the root or negligible."""

    def __init__(self, error: ModelError, kind: str, mass: float, el: ET.Element):
        super().__init__(str(error))
        self.error, self.kind, self.mass, self.el = error, kind, mass, el


def _name_visual_materials(root: ET.Element, r: _Reader) -> None:
    """urdfdom drops a visual whose ``<material>`` has no name (Drake writes them so): name them."""
    for link in root.findall("link"):
        for k, visual in enumerate(link.findall("visual")):
            material = visual.find("material")
            if material is not None and not material.get("name"):
                r.edits.append(lambda m=material, n=f"{link.get('name')}_visual_{k}": m.set("name", n))


def _read_links(root: ET.Element, r: _Reader) -> tuple[dict[str, Link], dict[str, _Questionable]]:
    links: dict[str, Link] = {}
    questionable: dict[str, _Questionable] = {}
    for el in root.findall("link"):
        name = el.get("name")
        if not name:
            raise r.error("a <link> has no 'name' attribute", el)
        if name in links:
            raise r.error(f"duplicate link name '{name}' (first defined at line {links[name].line})",
                          el, f"link '{name}'")
        inertial_el = el.find("inertial")
        inertial = None
        if inertial_el is not None:
            try:
                inertial = _read_inertial(inertial_el, r, f"link '{name}'")
            except _Questionable as q:
                questionable[name] = q
        links[name] = Link(name=name, inertial=inertial, line=r.lines.get(el))
        for geometry in el.findall("collision/geometry/plane"):  # Gazebo's floor written into the URDF
            r.warn(f"link '{name}'", geometry, "<plane> collision (a floor, not URDF geometry): ignored; the ground "
                   "is the plane z = 0 of the world")
    if not links:
        raise r.error("<robot> defines no <link>", root)
    return links, questionable


def _settle_questionable_inertials(root: ET.Element, r: _Reader, links: dict[str, Link], joints: dict[str, Joint],
                                   questionable: dict[str, _Questionable], root_link: str) -> None:
    """A static root of mass 0 (pybullet), a mass-0 frame on a fixed joint (feet, sensors) and
    negligible links with bad inertias become massless; anything else stays an error."""
    total = sum(link.inertial.mass for link in links.values() if link.inertial is not None)
    total += sum(q.mass for q in questionable.values() if q.mass > 0.0)
    parent_joint = {j.child: j for j in joints.values()}
    for name, q in questionable.items():
        who = f"link '{name}'"
        if q.kind == "zero_mass" and name == root_link:
            r.warn(who, q.el, "root link with mass 0 and a non-zero inertia (a static base): taken as a "
                   "massless frame")
        elif q.kind == "zero_mass" and parent_joint[name].type == "fixed":
            r.warn(who, q.el, f"mass 0 with a non-zero inertia, on fixed joint '{parent_joint[name].name}': "
                   "taken as a massless frame (its inertia is dropped)")
        elif q.kind == "inertia" and q.mass < NEGLIGIBLE_MASS_RATIO * total:
            r.warn(who, q.el, f"mass {q.mass:.3g} kg is {q.mass / total:.3g} of the robot's {total:.6g} kg "
                   f"(below {NEGLIGIBLE_MASS_RATIO:g}) and its inertia is not positive semi-definite: taken as massless")
        elif q.kind == "inertia" and q.mass < 1e-3 * total:
            said = str(q.error).split(f"{q.error.path}:{q.error.line}: ", 1)[-1]  # its message, without the place
            raise ModelError(f"{said} [link of {q.mass:.3g} kg: only links lighter than "
                             f"{NEGLIGIBLE_MASS_RATIO:g} of the robot's {total:.6g} kg are taken as massless; "
                             "fix the inertia, or remove the <inertial> of a sensor frame]",
                             path=q.error.path, element=q.error.element, line=q.error.line) from None
        else:
            raise q.error
        link_el = next(el for el in root.findall("link") if el.get("name") == name)
        links[name] = Link(name=name, inertial=None, line=links[name].line)
        r.edits.append(lambda link_el=link_el, el=q.el: link_el.remove(el))


def _read_inertial(el: ET.Element, r: _Reader, who: str) -> Inertial | None:
    origin = el.find("origin")
    com = r.vector(origin, "xyz", who)
    rpy = r.vector(origin, "rpy", who)
    mass_el = el.find("mass")
    if mass_el is None:
        raise r.error("<inertial> has no <mass> element (a massless frame has no <inertial> at all)",
                      el, who)
    mass = r.number(mass_el, "value", who)
    inertia_el = el.find("inertia")
    if inertia_el is None:
        raise r.error("<inertial> has no <inertia ixx ixy ixz iyy iyz izz> element", el, who)
    ixx, ixy, ixz, iyy, iyz, izz = (r.number(inertia_el, k, who)
                                    for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"))
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    if mass == 0.0 and not inertia.any():
        # ROS files write massless frames (ee_link, imu) as an all-zero <inertial>: a frame.
        return None
    if mass < 0.0:
        raise r.error(f"mass must be positive, got {mass_el.get('value').strip()} [kg] "
                      "(a massless frame has no <inertial> element, or an all-zero one)", mass_el, who)
    if mass == 0.0:
        raise _Questionable(r.error(f"mass must be positive, got {mass_el.get('value').strip()} [kg] "
                                    "(a massless frame has no <inertial> element, or an all-zero one)",
                                    mass_el, who), "zero_mass", mass, el)
    eig = np.linalg.eigvalsh(inertia)
    shown = ", ".join(f"{e:.6g}" for e in eig)
    # A point mass (all zero) or a rod (one zero moment) is a legitimate idealisation;
    # a negative principal moment is not, beyond rounding of the file's digits.
    if eig[0] < -(INERTIA_RTOL * abs(eig[-1]) + INERTIA_ATOL):
        raise _Questionable(r.error(
            f"inertia is not positive definite: eigenvalues [{shown}] [kg m^2] "
            "(a negative principal moment; check the signs of ixx, iyy, izz and the products)",
            inertia_el, who), "inertia", mass, el)
    return Inertial(mass=mass, com=com, inertia=inertia, rpy=rpy)


def _read_joints(root: ET.Element, r: _Reader, links: dict[str, Link]) -> dict[str, Joint]:
    joints: dict[str, Joint] = {}
    for el in root.findall("joint"):
        name = el.get("name")
        if not name:
            raise r.error("a <joint> has no 'name' attribute", el)
        who = f"joint '{name}'"
        if name in joints:
            raise r.error(f"duplicate joint name '{name}' (first defined at line {joints[name].line})",
                          el, who)
        jtype = el.get("type")
        if not jtype:
            raise r.error(f"has no 'type' attribute; valid types are: {', '.join(JOINT_TYPES)}", el, who)
        if jtype == "ball":  # Drake's name for a spherical joint
            r.warn(who, el, "type 'ball' (Drake) read as 'spherical'")
            jtype = "spherical"
        if jtype not in JOINT_TYPES:
            raise r.error(f"unknown joint type '{jtype}'; valid types are: {', '.join(JOINT_TYPES)}",
                          el, who)
        ends = {}
        for end in ("parent", "child"):
            end_el = el.find(end)
            if end_el is None:
                raise r.error(f"has no <{end} link=...> element", el, who)
            link = end_el.get("link")
            if not link:
                raise r.error(f"<{end}> has no 'link' attribute", end_el, who)
            if link not in links:
                raise r.error(f"joint '{name}' names {end} link '{link}', which is not defined",
                              end_el, who)
            ends[end] = link
        origin = el.find("origin")
        xyz = r.vector(origin, "xyz", who)
        rpy = r.vector(origin, "rpy", who)
        axis = _read_axis(el, r, who, jtype)
        effort, lower, upper = _read_limit(el, r, who, jtype)
        mimic = None
        mimic_el = el.find("mimic")
        # A <mimic> on a fixed joint couples nothing; urdfdom and Pinocchio ignore it (talos_reduced has some).
        if mimic_el is not None and jtype != "fixed":
            target = mimic_el.get("joint")
            if not target:
                raise r.error("<mimic> has no 'joint' attribute", mimic_el, who)
            mimic = Mimic(joint=target,
                          multiplier=r.number(mimic_el, "multiplier", who, default=1.0),
                          offset=r.number(mimic_el, "offset", who, default=0.0))
        joints[name] = Joint(name=name, type=jtype, parent=ends["parent"], child=ends["child"],
                             axis=axis, xyz=xyz, rpy=rpy, effort=effort, lower=lower, upper=upper,
                             mimic=mimic, line=r.lines.get(el))
    return joints


#: An ``rpy`` angle this close to a non-zero multiple of pi/2 is that multiple [rad] (``3.14`` is 1.6e-3 off pi).
ROUNDED_ANGLE_TOL = 2e-3

#: An effort at least this large (float max, 3.4028235e+38, from several exporters) means "no limit".
UNLIMITED_EFFORT = 1e30


def _read_limit(el: ET.Element, r: _Reader, who: str, jtype: str) -> tuple[float | None, float | None, float | None]:
    """``(effort, lower, upper)``; a missing or incomplete <limit> is accepted with a warning."""
    limit = el.find("limit")
    bounded = jtype in ("revolute", "prismatic")
    if limit is None:
        if bounded:
            r.warn(who, el, f"{jtype} without <limit>: taken as unbounded, with no motor unless named")
            r.edits.append(lambda: ET.SubElement(el, "limit", {
                "lower": f"{-UNBOUNDED_LIMIT:g}", "upper": f"{UNBOUNDED_LIMIT:g}", "effort": "0", "velocity": "0"}))
        return None, None, None
    lower = upper = None
    if bounded and limit.get("lower") is None and limit.get("upper") is None:
        r.warn(who, limit, f"{jtype} <limit> without lower and upper: taken as unbounded (not the range [0, 0])")
        limit_el = limit
        r.edits.append(lambda: limit_el.attrib.update(lower=f"{-UNBOUNDED_LIMIT:g}", upper=f"{UNBOUNDED_LIMIT:g}"))
    else:
        _unbounded_infinities(limit, r, who, jtype)
        lower = r.number(limit, "lower", who, default=0.0)
        upper = r.number(limit, "upper", who, default=0.0)
    values = {attr: (r.number(limit, attr, who) if limit.get(attr) is not None else None)
              for attr in ("effort", "velocity")}
    missing = [a for a, v in values.items() if v is None]
    negative = [a for a, v in values.items() if v is not None and v < 0.0]
    if missing or negative:
        said = [f"no '{a}'" for a in missing] + [f"{a}=\"{limit.get(a)}\"" for a in negative]
        r.warn(who, limit, f"<limit> with {' and '.join(said)}: taken as no "
               f"{'effort limit, so no motor unless named' if 'effort' in missing + negative else 'velocity limit'}")
        for a in missing + negative:
            r.edits.append(lambda a=a, limit=limit: limit.set(a, "0"))
    effort = values["effort"] if "effort" not in negative else None
    if effort is not None and effort >= UNLIMITED_EFFORT:
        r.warn(who, limit, f"<limit effort=\"{limit.get('effort')}\"> (a float's largest value, several exporters' "
               "\"no limit\"): a motor without a torque limit; name the motors with --actuated if it is not one")
        effort = math.inf
    if bounded and lower is not None and lower > upper:
        raise r.error(f"<limit> has lower {lower:g} > upper {upper:g}", limit, who)
    if not bounded:
        lower = upper = None  # urdfdom ignores position limits on other types
    return effort, lower, upper


def _unbounded_infinities(limit: ET.Element, r: _Reader, who: str, jtype: str) -> None:
    """``lower="-inf"`` / ``upper="inf"`` (Isaac and CAD exports) mean no bound: written as :data:`UNBOUNDED_LIMIT`."""
    said = []
    for attr, sign in (("lower", -1.0), ("upper", 1.0)):
        raw = (limit.get(attr) or "").strip()
        try:
            value = float(raw)
        except ValueError:
            continue  # r.number names the bad text
        if math.isinf(value) and math.copysign(1.0, value) == sign:
            said.append(f'{attr}="{raw}"')
            limit.set(attr, f"{sign * UNBOUNDED_LIMIT:g}")
    if said:
        r.warn(who, limit, f"{jtype} <limit {' '.join(said)}>: taken as unbounded")


def _expand_spherical(root: ET.Element, r: _Reader, links: dict[str, Link], joints: dict[str, Joint]) -> None:
    """Schedule the replacement of each spherical joint by revolute joints about x, y, z."""
    for j in joints.values():
        if j.type != "spherical":
            continue
        who = f"joint '{j.name}'"
        new_joints = [f"{j.name}_{a}" for a in "xyz"]
        new_links = [f"{j.name}_link_{a}" for a in "xy"]
        for n in new_joints + new_links:
            if n in joints or n in links:
                raise ModelError(f"{who}: spherical joints are expanded into joints {', '.join(new_joints)} "
                                 f"and links {', '.join(new_links)}, but '{n}' already exists; rename it",
                                 path=r.path, element=who, line=j.line)
        el = next(e for e in root.findall("joint") if e.get("name") == j.name)
        r.warn(who, el, f"spherical (pybullet's extension, which Pinocchio does not read): modelled as "
               f"revolute joints {', '.join(new_joints)} about x, y, z through massless links")
        r.edits.append(lambda el=el, j=j, new_joints=new_joints, new_links=new_links:
                       _replace_spherical(root, el, j, new_joints, new_links))


def _replace_spherical(root: ET.Element, el: ET.Element, j: Joint, new_joints: list[str],
                       new_links: list[str]) -> None:
    index = list(root).index(el)
    root.remove(el)
    parents = [j.parent, *new_links]
    children = [*new_links, j.child]
    elements = [ET.Element("link", {"name": n}) for n in new_links]
    for k, (name, axis) in enumerate(zip(new_joints, ("1 0 0", "0 1 0", "0 0 1"))):
        joint = ET.Element("joint", {"name": name, "type": "revolute"})
        ET.SubElement(joint, "parent", {"link": parents[k]})
        ET.SubElement(joint, "child", {"link": children[k]})
        if k == 0:
            ET.SubElement(joint, "origin", {"xyz": " ".join(repr(float(v)) for v in j.xyz),
                                            "rpy": " ".join(repr(float(v)) for v in j.rpy)})
        ET.SubElement(joint, "axis", {"xyz": axis})
        ET.SubElement(joint, "limit", {"lower": f"{-UNBOUNDED_LIMIT:g}", "upper": f"{UNBOUNDED_LIMIT:g}",
                                       "effort": "0", "velocity": "0"})
        elements.append(joint)
    for offset, new in enumerate(elements):
        root.insert(index + offset, new)


def _read_axis(el: ET.Element, r: _Reader, who: str, jtype: str) -> np.ndarray:
    axis_el = el.find("axis")
    default = np.array([1.0, 0.0, 0.0])
    if axis_el is None or jtype not in _AXIS_TYPES:
        return default  # urdfdom does not read <axis> on fixed and floating joints
    if axis_el.get("xyz") is None:
        raise r.error("<axis> has no 'xyz' attribute", axis_el, who)
    axis = r.vector(axis_el, "xyz", who)
    norm = float(np.linalg.norm(axis))
    if not norm > 0.0:
        raise r.error(f'<axis xyz="{axis_el.get("xyz")}"> has zero length', axis_el, who)
    return axis / norm


def _check_tree(root: ET.Element, r: _Reader, links: dict[str, Link], joints: dict[str, Joint]) -> str:
    parent_joint: dict[str, Joint] = {}
    for j in joints.values():
        if j.parent == j.child:
            raise ModelError(f"joint '{j.name}': link '{j.child}' is both its parent and its child",
                             path=r.path, element=f"joint '{j.name}'", line=j.line)
        if j.child in parent_joint:
            first = parent_joint[j.child]
            raise ModelError(f"joint '{j.name}': link '{j.child}' is the child of two joints, "
                             f"'{first.name}' (line {first.line}) and '{j.name}'",
                             path=r.path, element=f"joint '{j.name}'", line=j.line)
        parent_joint[j.child] = j
    roots = [name for name in links if name not in parent_joint]
    if len(roots) > 1:
        shown = ", ".join(f"'{n}'" for n in roots[:10]) + (" ..." if len(roots) > 10 else "")
        raise ModelError(f"more than one root link (links that are no joint's child): {shown}; "
                         "connect them with joints (a URDF is a single tree)",
                         path=r.path, element=f"link '{roots[1]}'", line=links[roots[1]].line)
    if not roots:
        raise ModelError("no root link: every link is a joint's child, so the joints form a cycle",
                         path=r.path, line=r.lines.get(root))
    children: dict[str, list[str]] = {}
    for j in joints.values():
        children.setdefault(j.parent, []).append(j.child)
    reached, stack = {roots[0]}, [roots[0]]
    while stack:
        for c in children.get(stack.pop(), ()):
            if c not in reached:
                reached.add(c)
                stack.append(c)
    unreached = [n for n in links if n not in reached]
    if unreached:
        # Every unreached link has one parent and never leads to the root: walk up to the loop.
        seen: list[str] = []
        link = unreached[0]
        while link not in seen:
            seen.append(link)
            link = parent_joint[link].parent
        loop = seen[seen.index(link):]
        names = [parent_joint[n].name for n in reversed(loop)]
        first = parent_joint[loop[-1]]
        raise ModelError(f"joint '{first.name}': joints form a cycle: {' -> '.join(names)} -> {names[0]}",
                         path=r.path, element=f"joint '{first.name}'", line=first.line)
    return roots[0]


def _check_mimics(r: _Reader, joints: dict[str, Joint]) -> None:
    for j in joints.values():
        if j.mimic is None:
            continue
        who = f"joint '{j.name}'"
        target = j.mimic.joint
        if target == j.name:
            raise ModelError(f"{who}: <mimic> names the joint itself", path=r.path, element=who, line=j.line)
        if target not in joints:
            raise ModelError(f"{who}: <mimic> names joint '{target}', which is not defined",
                             path=r.path, element=who, line=j.line)
        if j.type not in ONE_DOF_TYPES:
            raise ModelError(f"{who}: <mimic> on a {j.type} joint; only 1-DoF joints "
                             f"({', '.join(ONE_DOF_TYPES)}) can mimic", path=r.path, element=who, line=j.line)
        if joints[target].type not in ONE_DOF_TYPES:
            raise ModelError(f"{who}: <mimic> names {joints[target].type} joint '{target}'; only 1-DoF "
                             f"joints ({', '.join(ONE_DOF_TYPES)}) can be mimicked",
                             path=r.path, element=who, line=j.line)
    for j in joints.values():
        chain = [j.name]
        while joints[chain[-1]].mimic is not None:
            nxt = joints[chain[-1]].mimic.joint
            if nxt in chain:
                loop = chain[chain.index(nxt):]
                raise ModelError(f"joint '{nxt}': <mimic> elements form a cycle: {' -> '.join(loop)} -> {nxt}",
                                 path=r.path, element=f"joint '{nxt}'", line=joints[nxt].line)
            chain.append(nxt)


def _read_transmissions(root: ET.Element, r: _Reader, joints: dict[str, Joint]) -> tuple[str, ...]:
    names: dict[str, None] = {}
    for i, tr in enumerate(root.findall("transmission"), start=1):
        who = f"transmission '{tr.get('name')}'" if tr.get("name") else f"transmission #{i}"
        for jel in tr.findall("joint"):
            # ROS style <joint name="..."/>, or the old <joint>NAME</joint>.
            jname = jel.get("name") or (jel.text or "").strip()
            if not jname:
                raise r.error("has a <joint> without a name", jel, who)
            if jname not in joints:
                raise r.error(f"{who} names joint '{jname}', which is not defined", jel, who)
            names[jname] = None
    return tuple(names)
