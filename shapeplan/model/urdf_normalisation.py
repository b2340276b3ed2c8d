"""The text Pinocchio gets: the parsed tree with what urdfdom misreads rewritten.

``spherical`` joints become three revolute joints about x, y, z through massless links;
unnamed visual ``<material>`` elements (which urdfdom drops) are named; and ``rpy`` angles
within :data:`ROUNDED_ANGLE_TOL` of a non-zero multiple of pi/2, as CAD exporters round them,
are that multiple exactly. Each rewrite is scheduled on the reader (``_Reader.edits``) and
applied once validation is done.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

from ..errors import ModelError
from .parsed_urdf import Joint, Link
from .urdf_joints import UNBOUNDED_LIMIT
from .urdf_reader import _Reader

__all__ = ["ROUNDED_ANGLE_TOL"]

#: An ``rpy`` angle this close to a non-zero multiple of pi/2 is that multiple [rad] (``3.14`` is 1.6e-3 off pi).
ROUNDED_ANGLE_TOL = 2e-3


def _name_visual_materials(root: ET.Element, r: _Reader) -> None:
    """urdfdom drops a visual whose ``<material>`` has no name (Drake writes them so): name them."""
    for link in root.findall("link"):
        for k, visual in enumerate(link.findall("visual")):
            material = visual.find("material")
            if material is not None and not material.get("name"):
                r.edits.append(lambda m=material, n=f"{link.get('name')}_visual_{k}": m.set("name", n))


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
