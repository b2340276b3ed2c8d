"""What CAD exporters' rounding leaves on a wheel or a ball, and how the ground model removes it.

SolidWorks' URDF exporter (and many hand-written files) writes ``rpy="1.5708 0 0"`` and
``3.1416`` for pi/2 and pi: 3.7e-6 and 7.3e-6 rad off. Two wheel joints meant to share one axle
are then microradians apart, a wheel's inertia is written in a frame microradians off its spin
axis, and a wheel COM a few centimetres along the axle from its joint lands tens of nanometres
off the spin axis. Each of these makes the inertia matrix change as the wheel turns, and rolling
ties the wheel angle to the ground position: read literally, the ground coordinate becomes a
shape variable and the robot leaves the class the planner works on, over a residue no real
wheel has. The ground model therefore puts what is *meant* back before deciding structure:

* :func:`snap_axes` turns each wheel joint the contact finding took as a partner on the axle
  (its axis within 1e-3 rad of it, :data:`shapeplan.model.contact_shapes.HORIZONTAL_TOL`) onto the common
  axle, with one warning naming the joints and the largest angle;
* :func:`mass_on_axis` takes a wheel's COM within ``COM_RTOL * r`` of its **own** joint's axis
  onto that axis (a ball's onto its centre);
* :func:`inertia_about_axis` makes a wheel's spin axis a principal axis of its inertia when it
  is within :data:`INERTIA_RTOL` of being one, and its two moments across the axle equal (a
  wheel is symmetric about its axle; a turning two-wheeler would feel the difference), and
  :func:`isotropic_ball` a ball's inertia isotropic.

Larger departures are physical (a wheel mounted askew, an unbalanced wheel) and are kept as
written, with a warning that says what they do to the model. Every function edits the
element tree that is handed on to Pinocchio; the file itself is never written.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from typing import Iterable, Mapping

import numpy as np
import pinocchio as pin

__all__ = ["COM_RTOL", "INERTIA_RTOL", "snap_axes", "mass_on_axis", "inertia_about_axis",
           "isotropic_ball", "links_fixed_below", "fmt"]

#: A wheel's (ball's) COM closer than this * r to its axle (centre) is put on it (CAD offsets).
COM_RTOL = 0.05
#: A wheel's inertia products with its spin axis below this fraction of its trace are removed;
#: a ball's inertia within this of isotropic is made isotropic.
INERTIA_RTOL = 1e-3


def fmt(values) -> str:
    """Numbers as URDF attribute text, exactly (``repr`` of each float)."""
    return " ".join(repr(float(v)) for v in np.atleast_1d(values))


def _element(tree: ET.Element, tag: str, name: str) -> ET.Element:
    return next(e for e in tree.findall(tag) if e.get("name") == name)


def snap_axes(tree: ET.Element, joints: Mapping, placements: Mapping[str, np.ndarray], axle: np.ndarray,
              warnings: list[str]) -> None:
    """Write each wheel joint's ``<axis>`` exactly along the common axle ``axle`` (world, unit, (3,)).

    Args:
        tree: The URDF tree, edited in place.
        joints: The wheel joints (:class:`~shapeplan.model.parsed_urdf.Joint`), by name.
        placements: World placement (4, 4) of every link at the reference pose; a joint's axis is
            expressed in its child's frame there.
        axle: The common axle direction; each joint keeps its own sense along it.
        warnings: One line is appended when an axis moved.
    """
    moved: list[tuple[str, float]] = []
    for name, joint in joints.items():
        R = placements[joint.child][:3, :3]
        world = R @ np.asarray(joint.axis, dtype=float)
        sense = 1.0 if float(world @ axle) >= 0.0 else -1.0
        angle = math.atan2(float(np.linalg.norm(np.cross(world, sense * axle))), abs(float(world @ axle)))
        if angle <= 1e-15:
            continue
        el = _element(tree, "joint", name)
        axis_el = el.find("axis")
        if axis_el is None:
            axis_el = ET.SubElement(el, "axis")
        axis_el.set("xyz", fmt(R.T @ (sense * axle)))
        moved.append((name, angle))
    if moved:
        names = ", ".join(f"'{n}'" for n, _ in moved)
        worst = max(a for _, a in moved)
        warnings.append(f"wheel joint(s) {names} turn about axes up to {worst:.2g} rad off their common axle "
                        "(angles rounded by the exporter, such as 1.5708 for pi/2): snapped onto it")


def _inertial_el(tree: ET.Element, link: str) -> ET.Element:
    return _element(tree, "link", link).find("inertial")


def _inertial_origin(el: ET.Element) -> ET.Element:
    origin = el.find("origin")
    if origin is None:
        origin = ET.SubElement(el, "origin")
    return origin


def mass_on_axis(tree: ET.Element, inertial, name: str, placement: np.ndarray, point: np.ndarray,
                 axis: np.ndarray | None, radius: float, warnings: list[str], what: str = "wheel") -> None:
    """Put a CAD export's slightly offset COM of a wheel (ball) on its spin axis (centre), saying so.

    A COM off the axis makes gravity turn the wheel, which rolling couples to the ground position:
    physically true and, for the 0.1-2 mm of CAD exports, negligible; left in, it breaks the
    symmetry the planner relies on. Larger offsets (over ``COM_RTOL * radius``) are kept, with a warning.

    Args:
        tree: The URDF tree, edited in place.
        inertial: The link's :class:`~shapeplan.model.parsed_urdf.Inertial` (``None``: nothing to do).
        name: The link.
        placement: The link's world placement (4, 4) at the reference pose.
        point: A point of the spin axis (the wheel's own joint origin), or the ball's centre [m], (3,).
        axis: The wheel's own spin axis (world, unit, (3,)); ``None`` for a ball.
        radius: The wheel's (ball's) radius [m].
        what: ``"wheel"`` or ``"ball"``, for the message.
    """
    if inertial is None:
        return
    R, t = placement[:3, :3], placement[:3, 3]
    com = R @ inertial.com + t
    off = com - point if axis is None else (com - point) - axis * float(axis @ (com - point))
    size = float(np.linalg.norm(off))
    where = "axle" if axis is not None else "centre"
    if size <= 1e-15:
        return
    if size > COM_RTOL * radius:
        warnings.append(f"{what} '{name}': its COM is {size * 1e3:.3g} mm off its {where}, so gravity turns it "
                        "as it rolls (kept as written)")
        return
    _inertial_origin(_inertial_el(tree, name)).set("xyz", fmt(R.T @ (com - off - t)))
    warnings.append(f"{what} '{name}': its COM, {size * 1e3:.3g} mm off its {where} (a CAD export's offset), "
                    f"is taken on the {where}, so that gravity does not turn the {what}")


def _world_inertia(inertial, placement: np.ndarray) -> np.ndarray:
    """The inertia about the COM in world axes at the reference pose, (3, 3) [kg m^2]."""
    R = placement[:3, :3] @ pin.rpy.rpyToMatrix(*map(float, inertial.rpy))
    return R @ inertial.inertia @ R.T


def _write_inertia(tree: ET.Element, name: str, placement: np.ndarray, world: np.ndarray) -> None:
    """Write ``world`` (3, 3) back as the link's inertia, in the link frame (inertial ``rpy`` 0)."""
    el = _inertial_el(tree, name)
    origin = _inertial_origin(el)
    origin.set("rpy", "0.0 0.0 0.0")
    R = placement[:3, :3]
    I = R.T @ world @ R
    I = 0.5 * (I + I.T)
    inertia = el.find("inertia")
    for attr, (i, j) in {"ixx": (0, 0), "ixy": (0, 1), "ixz": (0, 2), "iyy": (1, 1), "iyz": (1, 2),
                         "izz": (2, 2)}.items():
        inertia.set(attr, repr(float(I[i, j])))


def inertia_about_axis(tree: ET.Element, inertial, name: str, placement: np.ndarray, axis: np.ndarray,
                       warnings: list[str]) -> None:
    """Make a wheel's inertia symmetric about its spin axis ``axis`` (world, unit, (3,)) when it is not.

    As a wheel turns about ``a`` its inertia turns with it. What the robot feels stays the same
    only when the inertia is symmetric about ``a``: ``a`` a principal axis (``I a = I_a a``) and
    the two moments across it equal, as they are for every wheel with three or more spokes, a disc
    or a rim. Two departures are what files contain:

    * products ``p = I a - I_a a``, from an inertia written in a frame a rounded angle off the
      axle. They make the inertia change with the wheel angle even along a straight line; within
      :data:`INERTIA_RTOL` of the trace they are removed, further off the inertia is kept as
      written, with a warning (a wheel mounted askew);
    * unequal moments across the axle, most often a tensor written for a cylinder along the link's
      z while the wheel spins about another axis. Rolling straight does not feel them, but a
      turning robot's yaw inertia would change as the wheel turns; they are replaced by their mean
      (the moment about the axle and the trace kept), with a warning that gives both and the axis
      the file's tensor is symmetric about, when that is not the axle.
    """
    if inertial is None:
        return
    world = _world_inertia(inertial, placement)
    spin = float(axis @ world @ axis)
    products = world @ axis - spin * axis
    off = float(np.linalg.norm(products))
    trace = float(np.trace(world))
    if off > INERTIA_RTOL * trace:
        warnings.append(f"wheel '{name}': its spin axis is not a principal axis of its inertia (products "
                        f"{off / trace:.2g} of its trace), so the robot's inertia changes as the wheel turns "
                        "(kept as written)")
        return
    across = np.eye(3) - np.outer(axis, axis)
    transverse = np.linalg.eigvalsh(across @ world @ across)[1:]  # the two moments across the axle (the 0 dropped)
    spread = float(transverse[1] - transverse[0])
    if off <= 1e-15 * trace and spread <= 1e-15 * trace:
        return
    _write_inertia(tree, name, placement, spin * np.outer(axis, axis) + 0.5 * (trace - spin) * across)
    if off > 1e-15 * trace:
        warnings.append(f"wheel '{name}': its inertia, written in a frame a little off its spin axis (products "
                        f"{off / trace:.2g} of its trace, a rotated frame rounded by the exporter), is turned onto it")
    if spread > 1e-6 * trace:  # below, a rounding's residue the products' warning covers (or none at all)
        warnings.append(f"wheel '{name}': its moments of inertia across the axle differ ({transverse[0]:.6g} and "
                        f"{transverse[1]:.6g} kg m^2{_symmetric_about(world, axis, placement)}), so a turning "
                        f"robot's yaw inertia would change as the wheel turns: taken as their mean "
                        f"{0.5 * (trace - spin):.6g} kg m^2, the moment about the axle ({spin:.6g} kg m^2) kept")


def _symmetric_about(world: np.ndarray, axis: np.ndarray, placement: np.ndarray) -> str:
    """``"; ... symmetric about the link's z axis, not its axle ..."`` when the tensor has another axis of symmetry."""
    moments, vectors = np.linalg.eigh(world)
    gaps = np.abs(np.diff(moments))
    if gaps.max() <= 1e-9 * moments.sum():
        return ""
    lone = 0 if gaps[1] <= 1e-6 * moments.sum() else 2 if gaps[0] <= 1e-6 * moments.sum() else None
    if lone is None:
        return ""
    unique = vectors[:, lone]
    if abs(float(unique @ axis)) > 1.0 - 1e-9:
        return ""
    local = placement[:3, :3].T @ unique
    k = int(np.argmax(np.abs(local)))
    named = f"the link's {'xyz'[k]} axis" if abs(local[k]) > 1.0 - 1e-6 else "another axis"
    return (f"; the tensor is symmetric about {named} with the moment {moments[lone]:.6g} kg m^2, not about the "
            "axle: was it written for a cylinder along that axis?")


def isotropic_ball(tree: ET.Element, inertial, name: str, placement: np.ndarray, warnings: list[str]) -> None:
    """Make a ball's inertia isotropic (the mean of its principal moments) when within :data:`INERTIA_RTOL`.

    The ball's orientation is modelled by two angles without spin, exact for an isotropic ball;
    an inertia a CAD export's rounding left a little anisotropic would make the inertia matrix
    change with the ball's angles, so with the ground position. Further off, it is kept with a
    warning.
    """
    if inertial is None:
        return
    world = _world_inertia(inertial, placement)
    eig = np.linalg.eigvalsh(world)
    mean = float(eig.mean())
    off = float(np.abs(world - mean * np.eye(3)).max())
    if off <= 1e-15 * mean:
        return
    said = ", ".join(f"{e:.4g}" for e in eig)
    if off > INERTIA_RTOL * 3.0 * mean:
        warnings.append(f"ball '{name}' is not isotropic (principal inertias {said} kg m^2): its orientation is "
                        "modelled by two angles, exact only for an isotropic ball")
        return
    _write_inertia(tree, name, placement, mean * np.eye(3))
    warnings.append(f"ball '{name}': its inertia (principal moments {said} kg m^2) is taken as isotropic, "
                    f"{mean:.6g} kg m^2, as a ball's orientation is modelled by two angles")


def links_fixed_below(joints: Iterable, link: str) -> list[str]:
    """``link`` and every link welded below it by fixed joints (a tyre fixed to its hub)."""
    joints = list(joints)
    out, stack = [link], [link]
    while stack:
        parent = stack.pop()
        for j in joints:
            if j.parent == parent and j.type == "fixed":
                out.append(j.child)
                stack.append(j.child)
    return out
