"""A validated URDF as frozen values: the :class:`Description`, its links and joints.

:func:`shapeplan.model.description.parse_urdf` makes them; they are the contract between
parsing and :mod:`shapeplan.model.system`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["Inertial", "Link", "Mimic", "Joint", "Description", "MOVABLE_TYPES", "JOINT_TYPES", "ONE_DOF_TYPES"]

#: Joint types of the URDF specification, and pybullet's ``spherical``.
JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar", "spherical")
#: Joint types with at least one degree of freedom.
MOVABLE_TYPES = ("revolute", "continuous", "prismatic", "floating", "planar", "spherical")
#: Joint types with exactly one degree of freedom (the ones a <mimic> or coupling may relate).
ONE_DOF_TYPES = ("revolute", "continuous", "prismatic")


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
        transmissions: Names of the joints named in ``<transmission>`` elements or commanded by a
            ``<ros2_control>`` block, in file order: the file's motors.
        commanded: Those a ``<ros2_control>`` block commands.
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
    commanded: tuple[str, ...] = field(default=())
    xml: str = ""
    source_xml: str = ""
    warnings: tuple[str, ...] = field(default=())

    def movable_joints(self) -> list[Joint]:
        """Movable joints in file order."""
        return [j for j in self.joints.values() if j.movable]
