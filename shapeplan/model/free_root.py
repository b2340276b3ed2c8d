"""The free body of a free-root URDF, and where the reference pose puts each of its links.

Published URDFs of balancing robots are rooted at the body (``base_link``, with mass, no
``world`` link; or ``world`` -floating-> body): the simulator gives the body six free DoF and
the ground holds it up. :func:`find_free_root` finds that body. The reference pose has every
joint at 0 (or at its locked value) and the root where the file (or its floating joint) puts
it, with gravity along -z; :func:`_placements` places every link of the free body's tree there.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np
import pinocchio as pin

from ..errors import ModelError
from .cad_offsets import links_fixed_below
from .parsed_urdf import Description

__all__ = ["FreeRoot", "find_free_root"]


@dataclass(frozen=True)
class FreeRoot:
    """The free body of a URDF and where the reference pose puts it.

    Attributes:
        link: The link that becomes the child of the lean joint(s) (the file's root link, or
            the child of a ``floating`` joint from ``world``).
        pose: Its placement in the world at the reference pose, shape (4, 4) [m].
        removed_links: The ``world`` link(s) dropped from the tree.
        removed_joints: The ``floating`` joint dropped from the tree.
        why: How the free root was recognised (for messages).
        slides: The prismatic joints from the world that the file moves a ball or wheel on, its
            rolling hand-coded elsewhere (:func:`find_sliding_contact`); removed with the world.
        driven_slides: Those of them with an effort limit (a force no balancing robot has).
    """

    link: str
    pose: np.ndarray
    removed_links: tuple[str, ...] = ()
    removed_joints: tuple[str, ...] = ()
    why: str = ""
    slides: tuple[str, ...] = ()
    driven_slides: tuple[str, ...] = ()


def _fixed_cluster(description: Description, link: str) -> list[str]:
    """``link`` and every link welded to it by fixed joints below it."""
    return links_fixed_below(description.joints.values(), link)


def find_free_root(description: Description) -> FreeRoot | None:
    """The free body of the URDF, or ``None`` when its root is fixed to the world.

    The root is free when its link (with the links fixed to it, e.g. a massless
    ``base_footprint`` over ``base_link``) carries mass and is not ``world``, or when a
    ``floating`` joint leaves it. A massless root with no floating joint (``world``, a static
    ``slideBar``) is the world.

    Raises:
        ModelError: Several floating joints leave the root, or the ``world`` link carries other
            links besides the floating body.
    """
    root = description.root
    cluster = _fixed_cluster(description, root)
    floating = [j for j in description.joints.values() if j.parent in cluster and j.type == "floating"]
    massive = [n for n in cluster if description.links[n].inertial is not None]
    if root != "world" and massive and not floating:
        what = f"root link '{root}' has mass" if root in massive else \
            f"root link '{root}' is fixed to link '{massive[0]}', which has mass"
        return FreeRoot(link=root, pose=np.eye(4), why=f"{what} and no joint to 'world'")
    if not floating:
        return None
    if len(floating) > 1:
        names = ", ".join(f"'{j.name}'" for j in floating)
        raise ModelError(f"floating joints {names} all leave the root: a robot on the ground has one free body",
                         path=description.path, element=f"joint '{floating[1].name}'", line=floating[1].line)
    joint = floating[0]
    others = [j for j in description.joints.values() if j.parent in cluster and j is not joint]
    if others or massive:
        what = f"joint '{others[0].name}'" if others else f"link '{massive[0]}' (with mass)"
        raise ModelError(f"floating joint '{joint.name}' makes '{joint.child}' a free body, but root link "
                         f"'{root}' also carries {what}; the world can carry nothing else",
                         path=description.path, element=f"joint '{joint.name}'", line=joint.line)
    return FreeRoot(link=joint.child, pose=_transform(joint.xyz, joint.rpy), removed_links=tuple(cluster),
                    removed_joints=(joint.name,), why=f"joint '{joint.name}' is floating")


def _transform(xyz, rpy) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = pin.rpy.rpyToMatrix(*map(float, rpy))
    T[:3, 3] = np.asarray(xyz, dtype=float)
    return T


def _joint_motion(joint, value: float) -> np.ndarray:
    T = np.eye(4)
    if joint.type in ("revolute", "continuous"):
        T[:3, :3] = pin.AngleAxis(value, np.asarray(joint.axis, dtype=float)).matrix()
    elif joint.type == "prismatic":
        T[:3, 3] = value * np.asarray(joint.axis, dtype=float)
    return T


def _placements(description: Description, free: FreeRoot, locked: Mapping[str, float]) -> dict[str, np.ndarray]:
    """World placement (4, 4) of every link of the free body's tree at the reference pose."""
    out = {free.link: free.pose}
    stack = [free.link]
    while stack:
        parent = stack.pop()
        for j in description.joints.values():
            if j.parent == parent:
                out[j.child] = out[parent] @ _transform(j.xyz, j.rpy) @ _joint_motion(j, locked.get(j.name, 0.0))
                stack.append(j.child)
    return out
