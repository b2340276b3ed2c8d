"""A URDF's links and their mass: each ``<inertial>`` read and checked, and what is a massless frame.

An ``<inertial>`` with mass 0 or an inertia that is not positive semi-definite is an error,
unless its link is a static root of mass 0 (pybullet), a mass-0 frame on a fixed joint (feet,
sensors) or negligible against the robot (below :data:`NEGLIGIBLE_MASS_RATIO` of its mass):
then the link is a massless frame, with one warning line.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

from ..errors import ModelError
from .parsed_urdf import Inertial, Joint, Link
from .urdf_reader import _Reader

__all__ = ["NEGLIGIBLE_MASS_RATIO", "INERTIA_RTOL", "INERTIA_ATOL"]

#: A link lighter than this fraction of the robot's total mass, with an invalid inertia, is massless
#: (a 1e-5 kg sensor link on a robot of 1 kg or more; dropping it changes M by at most this fraction).
NEGLIGIBLE_MASS_RATIO = 1e-5
#: Rounding tolerance on a negative principal moment of inertia, relative to the largest.
INERTIA_RTOL = 1e-9
#: Absolute rounding tolerance on a principal moment [kg m^2] (files print 1e-35 for zero).
INERTIA_ATOL = 1e-15


class _Questionable(Exception):
    """An <inertial> that is an error unless its link turns out to be the root or negligible."""

    def __init__(self, error: ModelError, kind: str, mass: float, el: ET.Element):
        super().__init__(str(error))
        self.error, self.kind, self.mass, self.el = error, kind, mass, el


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
