"""What a URDF (plus optional sidecar) says, read and validated before Pinocchio sees it.

Pinocchio turns most structural URDF errors into one opaque ``ValueError`` (the reason
goes to file descriptor 2) and loads others silently (zero mass, missing inertia).
This module reads the file with :mod:`xml.etree.ElementTree` (:mod:`.urdf_reader`), checks
everything shapeplan relies on (the links in :mod:`.urdf_links`, the joints in
:mod:`.urdf_joints`, the tree here), and raises :class:`~shapeplan.errors.ModelError` naming
the file, line and element at fault.

Published files follow conventions urdfdom (inside Pinocchio) refuses or misreads. Each is
accepted with one warning line (:attr:`~shapeplan.model.parsed_urdf.Description.warnings`)
naming the element and what was assumed, and the text handed to Pinocchio
(:attr:`~shapeplan.model.parsed_urdf.Description.xml`) is normalised from the parsed tree:

- ``spherical`` joints (pybullet; Drake's ``ball``): replaced by three revolute joints ``<joint>_x``,
  ``<joint>_y``, ``<joint>_z`` about x, y, z (intrinsic x-y-z angles) through massless links
  ``<joint>_link_x``, ``<joint>_link_y``; :attr:`~shapeplan.model.parsed_urdf.Description.joints`
  keeps the declared ``spherical`` type;
- a root link written with mass 0 and a non-zero inertia (pybullet's static base), or such a
  link on a fixed joint (feet, sensor frames): a massless frame;
- ``prismatic``/``revolute`` joints without ``<limit>`` (Drake): unbounded and without a
  motor; ``<limit>`` without ``effort`` or ``velocity``, or with negative values (``-1``):
  no effort limit, so no motor unless the joint is named (``--actuated``, a transmission,
  the sidecar);
- a link of negligible mass (below :data:`~shapeplan.model.urdf_links.NEGLIGIBLE_MASS_RATIO` of
  the total) whose inertia is not positive semi-definite (sensor links): massless;
- a default XML namespace on ``<robot>`` (Drake's ``xmlns="http://drake.mit.edu"``): ignored;
- an empty ``<robot name="">`` (pybullet): the file's stem;
- an effort of float max (``3.4028235e+38``, several exporters' "no limit"): a motor without a
  torque limit;
- a ``<plane>`` collision (a floor written into the file): ignored;
- an ``rpy`` angle within :data:`~shapeplan.model.urdf_normalisation.ROUNDED_ANGLE_TOL` of a
  non-zero multiple of pi/2 (``1.5708``, ``3.1416``, as CAD exporters round them): that
  multiple, exactly.

Unnamed visual ``<material>`` elements (Drake) are given a name in the text for Pinocchio,
without a warning: urdfdom would drop those visuals, and colours change no dynamics.

What leaves the model ambiguous (a duplicate joint name, a missing parent, a loop) is an
error naming the culprit.

The text Pinocchio gets is rewritten in :mod:`.urdf_normalisation`. The dataclasses of
:mod:`shapeplan.model.parsed_urdf` are the contract between parsing and :mod:`shapeplan.model.system`.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

from ..errors import ModelError
from .parsed_urdf import Description, Joint, Link
from .urdf_joints import (
    _check_mimics,
    _plugin_wheel_torques,
    _read_joints,
    _read_transmissions,
    _ros2_control_motors,
    _say_joint_dynamics,
)
from .urdf_links import _read_links, _settle_questionable_inertials
from .urdf_normalisation import _expand_spherical, _name_visual_materials, _snap_rounded_angles
from .urdf_reader import _load_text, _parse_xml, _Reader

__all__ = ["parse_urdf", "read_description", "validate_tree"]

#: Drake's URDF extensions that add joints or constraints: ignoring them would change the robot.
_DRAKE_KINEMATICS = {
    "drake:joint": "a planar or ball joint between two links",
    "drake:ball_constraint": "a loop-closing ball constraint",
    "drake:linear_bushing_rpy": "a force element between two frames",
}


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


def validate_tree(root: ET.Element, xml: str, *, path: str | os.PathLike | None = None,
                  lines: dict | None = None) -> Description:
    """Validate a URDF held as an ElementTree: what :func:`parse_urdf` checks once the text is parsed.

    For a tree written rather than read (the ground model's re-rooted file), so that it is never
    parsed back from its text.

    Args:
        root: The ``<robot>`` element, as ``xml`` parses (no comments); normalised in place.
        xml: The text the tree was written as (``source_xml``; also ``xml`` when nothing needs
            normalising).
        path: The file name to use in messages.
        lines: Each element's 1-based line in ``xml``, for messages.

    Raises:
        ModelError: As :func:`parse_urdf`.
    """
    return _validate(root, _Reader(Path(path) if path is not None else None, dict(lines or {})), xml)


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
    joints, commanded = _ros2_control_motors(root, r, joints)
    transmissions = tuple(dict.fromkeys(_read_transmissions(root, r, joints) + commanded))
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
                       transmissions=transmissions, commanded=commanded, xml=normalized, source_xml=xml,
                       warnings=tuple(r.warnings))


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
