"""A ball or wheel that a world-rooted file only slides, its rolling hand-coded elsewhere.

MPC libraries write ballbots (and wheeled pendulums) rooted at the world, the ball moved by
prismatic joints: :func:`find_sliding_contact` recognises the pattern and makes the sliding
link a free root that stands on the ground, as :mod:`shapeplan.model.ground` then models it.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ModelError
from .contact_hints import _sidecar_name
from .contact_shapes import AXLE_TOL, HORIZONTAL_TOL, PARTNER_RTOL, _Shape, _sphere_or_cylinder
from .free_root import FreeRoot, _fixed_cluster, _transform
from .parsed_urdf import Description
from .spec import GroundSpec

__all__ = ["find_sliding_contact"]


def find_sliding_contact(description: Description, ground: GroundSpec | None) -> FreeRoot | None:
    """A ball (or wheel) that the file only slides, its rolling hand-coded elsewhere; ``None`` when none.

    MPC libraries write ballbots world-rooted: ``world -P(x)-> -P(y)-> ball`` (mass and inertia
    given, a sphere that may be a visual only) ``-> yaw/pitch/roll revolutes -> body``, with
    efforts on the prismatic joints: the ball translates but never turns. Read literally that is
    a cart pushed at its centre. It is recognised when the sliding link's sphere (a horizontal
    cylinder across the one prismatic axis, for a wheel) has its centre one radius above the
    ground, or when ``[ground]`` says so; the prismatic joints and the world are then dropped
    and the link stands on the ground as a free root (:func:`reroot`), rolling without slip.

    Raises:
        ModelError: The pattern is there but the centre is not one radius above the ground and
            no ``[ground]`` says what it is.
    """
    root = description.root
    cluster = _fixed_cluster(description, root)
    if any(description.links[n].inertial is not None for n in cluster):
        return None
    slides, links, pose, T = [], list(cluster), None, np.eye(4)
    current = cluster
    while len(slides) < 2:
        out = [j for j in description.joints.values() if j.parent in current and j.type != "fixed"]
        if len(out) != 1 or out[0].type != "prismatic":
            break
        joint = out[0]
        T = T @ _transform(joint.xyz, joint.rpy)
        axis = T[:3, :3] @ np.asarray(joint.axis, dtype=float)
        if abs(axis[2]) > HORIZONTAL_TOL or any(abs(float(axis @ a)) > HORIZONTAL_TOL for _, a in slides):
            break
        slides.append((joint, axis))
        current = _fixed_cluster(description, joint.child)
        if any(description.links[n].inertial is not None for n in current):
            pose = T
            break
        links.extend(current)
    if pose is None or not slides:
        return None
    link = slides[-1][0].child
    found = _sphere_or_cylinder(description, link)
    given = ground is not None and (ground.link == link or (ground.link is None and ground.radius is not None))
    if found is None and not given:
        return None
    kind, radius, centre, shape_axis = found if found is not None else (ground.kind or "ball", ground.radius, np.zeros(3), np.zeros(3))
    kind = {"sphere": "ball", "cylinder": "wheel"}.get(kind, kind)
    if ground is not None and ground.radius is not None:
        radius = ground.radius
    world_axis = pose[:3, :3] @ shape_axis
    if kind == "ball" and len(slides) != 2 or kind == "wheel" and (
            len(slides) != 1 or abs(world_axis[2]) > HORIZONTAL_TOL or abs(float(world_axis @ slides[0][1])) > HORIZONTAL_TOL):
        return None
    height = float((pose[:3, :3] @ centre + pose[:3, 3])[2])
    names = ", ".join(f"'{j.name}'" for j, _ in slides)
    if not given and abs(height - radius) > max(AXLE_TOL, PARTNER_RTOL * radius):
        raise ModelError(f"link '{link}' ({kind}, radius {radius:.4g} m) slides on prismatic joint(s) {names} from "
                         f"the world, as files whose rolling is hand-coded elsewhere write a {kind}, but its centre is "
                         f"{height:.4g} m above the ground, not one radius: to roll it on the ground, add [ground] "
                         f"link = \"{link}\" to {_sidecar_name(description)}; to keep it a cart pushed along the "
                         f"ground, give it a box collision", path=description.path, element=f"link '{link}'")
    why = f"link '{link}' slides on prismatic joint(s) {names} from the world, its rolling not in the file"
    return FreeRoot(link=link, pose=pose, removed_links=tuple(links), removed_joints=tuple(j.name for j, _ in slides),
                    why=why, slides=tuple(j.name for j, _ in slides),
                    driven_slides=tuple(j.name for j, _ in slides if (j.effort or 0.0) > 0.0))


def _slid_shape(description: Description, free: FreeRoot, ground: GroundSpec | None) -> _Shape:
    """The sliding link's sphere or cylinder from its visuals (no collision), or ``[ground] radius`` at its frame."""
    found = _sphere_or_cylinder(description, free.link)
    if found is None:
        kind, radius, centre, axis = "sphere", ground.radius, np.zeros(3), np.array([0.0, 0.0, 1.0])
    else:
        kind, radius, centre, axis = found
    if ground is not None and ground.radius is not None:
        radius = ground.radius
    centre = free.pose[:3, :3] @ centre + free.pose[:3, 3]
    axis = free.pose[:3, :3] @ axis
    lowest = centre[2] - radius if kind == "sphere" else centre[2] - radius * math.sqrt(max(0.0, 1.0 - axis[2] ** 2))
    return _Shape(link=free.link, geometry=kind, centre=centre, axis=axis, radius=radius, lowest=lowest,
                  visual=found is not None)
