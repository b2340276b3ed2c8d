"""A URDF's joints: type, ends, axis, limits, mimics, transmissions and ``<ros2_control>``, read and checked.

Limits as published files write them are accepted with one warning line each: a missing
``<limit>`` (Drake) is unbounded and without a motor; no ``effort`` or ``velocity``, or a
negative one (``-1``), is no limit; ``lower="-inf"`` / ``upper="inf"`` is unbounded; an effort of
float max is a motor without a torque limit. A wheel joint without an effort takes the torque
of a Gazebo drive plugin that names it, or the range of its ``<ros2_control>`` effort command.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np

from ..errors import ModelError
from .parsed_urdf import JOINT_TYPES, ONE_DOF_TYPES, Joint, Link, Mimic
from .urdf_reader import _Reader

__all__ = ["UNBOUNDED_LIMIT", "UNLIMITED_EFFORT", "plugin_wheel_separations"]

#: Position limit written into the XML for Pinocchio for a joint declared without one [rad or m].
UNBOUNDED_LIMIT = 1e6
#: Joint types for which urdfdom reads <axis> (it ignores it on fixed and floating joints).
_AXIS_TYPES = ("revolute", "continuous", "prismatic", "planar")

#: An effort at least this large (float max, 3.4028235e+38, from several exporters) means "no limit".
UNLIMITED_EFFORT = 1e30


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


def _say_joint_dynamics(root: ET.Element, r: _Reader) -> None:
    """One warning for the file's ``<dynamics damping friction>``: the planner and the Pinocchio plant lack them."""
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
                          "which the integral action of the tracking loop absorbs; engine='mujoco' simulates them, "
                          "as MuJoCo reads the file)")


#: Gazebo plugin parameters that give a wheel motor's torque [N m] (gazebo_ros_diff_drive, ROS 2 and ROS 1).
_PLUGIN_TORQUE_TAGS = ("maxwheeltorque", "wheeltorque", "torque")
#: Gazebo plugin parameters that name the wheel joints they drive.
_PLUGIN_JOINT_TAGS = ("leftjoint", "rightjoint", "joint")


def _plugin_tag(el) -> str:
    """A Gazebo plugin parameter's name, ROS 1's ``wheelSeparation`` and ROS 2's ``wheel_separation`` alike."""
    return el.tag.rsplit("}", 1)[-1].lower().replace("_", "") if isinstance(el.tag, str) else ""


def plugin_wheel_separations(root: ET.Element) -> list[tuple[str, str, float]]:
    """``(plugin name, parameter as written, value [m])`` of every drive plugin's finite wheel separation."""
    out = []
    for plugin in (el for el in root.iter() if isinstance(el.tag, str) and el.tag.rsplit("}", 1)[-1] == "plugin"):
        for el in plugin:
            if _plugin_tag(el) != "wheelseparation":
                continue
            try:
                value = float((el.text or "").strip())
            except ValueError:
                continue
            if math.isfinite(value):
                out.append((plugin.get("name", ""), el.tag, value))
    return out


def _plugin_wheel_torques(root: ET.Element, r: _Reader, joints: dict) -> dict:
    """Wheel joints without ``<limit effort>`` take a Gazebo drive plugin's wheel torque as their effort limit, saying so."""
    from dataclasses import replace

    tag = _plugin_tag

    for plugin in root.iter("plugin"):
        torque = next(((el.tag, (el.text or "").strip()) for el in plugin if tag(el) in _PLUGIN_TORQUE_TAGS), None)
        try:
            value = float(torque[1]) if torque is not None else math.nan
        except ValueError:
            value = math.nan
        if not (math.isfinite(value) and value > 0):
            _unrated_drive(plugin, r, joints, tag)
            continue
        for el in plugin:
            name = (el.text or "").strip()
            if tag(el) in _PLUGIN_JOINT_TAGS and name in joints and not joints[name].effort:
                said = "no <limit effort>" if joints[name].effort is None else '<limit effort="0">'
                joints[name] = replace(joints[name], effort=value)
                r.warn(f"joint '{name}'", el, f"{said}; the <gazebo> plugin '{plugin.get('name', '')}' "
                       f"says <{torque[0]}>{torque[1]}</{torque[0]}>: taken as its effort limit [N m]")
    return joints


def _unrated_drive(plugin: ET.Element, r: _Reader, joints: dict, tag) -> None:
    """A drive plugin (``<left_joint>``/``<right_joint>``) without a torque: its wheels are motors, unrated.

    ``gz-sim-diff-drive-system`` and the like command the wheels' speeds and give no torque; a
    wheel joint they name with no ``<limit effort>`` is then a motor with no rating.
    """
    from dataclasses import replace

    sides = [el for el in plugin if tag(el) in ("leftjoint", "rightjoint")]
    for el in sides:
        name = (el.text or "").strip()
        if name in joints and not joints[name].effort:
            said = "no <limit effort>" if joints[name].effort is None else '<limit effort="0">'
            joints[name] = replace(joints[name], effort=math.inf)
            r.warn(f"joint '{name}'", el, f"{said}; the <gazebo> plugin '{plugin.get('name', '')}' drives it and "
                   "gives no torque: taken as a motor without a rating")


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


def _ros2_control_motors(root: ET.Element, r: _Reader, joints: dict) -> tuple[dict, tuple[str, ...]]:
    """The joints a ``<ros2_control>`` block commands (ROS 2's way to declare a motor), and their ratings.

    A ``<joint>`` of ``<ros2_control>`` with a ``<command_interface>`` (effort, velocity or
    position) is driven by a motor; one with only ``<state_interface>`` is measured, not driven.
    A commanded joint without ``<limit effort>`` takes the range of its ``effort`` command
    interface (``<param name="min">``/``"max"``) as its effort limit, saying so.

    Returns:
        ``(joints, commanded)``: the joints (efforts filled in), and the commanded joints' names
        in file order.
    """
    from dataclasses import replace

    commanded: dict[str, None] = {}
    for block in root.iter("ros2_control"):
        who = f"<ros2_control name=\"{block.get('name', '')}\">"
        for jel in block.findall("joint"):
            name = jel.get("name", "")
            interfaces = jel.findall("command_interface")
            if not interfaces:
                continue
            if name not in joints:
                raise r.error(f"{who} commands joint '{name}', which is not defined", jel, who)
            commanded[name] = None
            effort = next((el for el in interfaces if el.get("name") == "effort"), None)
            if effort is None or joints[name].effort:
                continue
            bounds = []
            for param in effort.findall("param"):
                if param.get("name") in ("min", "max"):
                    try:
                        bounds.append(abs(float((param.text or "").strip())))
                    except ValueError:
                        pass
            value = max(bounds, default=math.nan)
            if math.isfinite(value) and value > 0:
                joints[name] = replace(joints[name], effort=value)
                r.warn(f"joint '{name}'", effort, f"no <limit effort>; its {who} effort command interface ranges "
                       f"to ±{value:g}: taken as its effort limit [N m]")
    return joints, tuple(commanded)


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
