"""Where the viewer's camera stands: the point it orbits and its position, framing the whole motion."""

from __future__ import annotations

import math

import numpy as np

_FOV_Y = 75.0  # [deg], meshcat 0.3.2's default perspective camera
_VIEW = np.array([0.35, -1.0, 0.6]) / np.linalg.norm([0.35, -1.0, 0.6])  # target -> camera, world Z up
_MIN_DISTANCE, _MAX_DISTANCE = 1.5, 90.0  # [m]: the camera's far plane is at 100 m
_MARGIN = 0.85  # fraction of the field of view the motion may fill
_ASPECT = 4 / 3  # narrowest window (width / height) the framing is computed for


def _extent(drawables: list, placements: np.ndarray) -> np.ndarray:
    """Points (F*G*2, 3) [m] bounding the space the robot sweeps (centre of each shape ± its radius)."""
    points = []
    for g, d in enumerate(drawables):
        centre, radius = d.shape.bounds()
        c = placements[:, g, :3, :3] @ centre + placements[:, g, :3, 3]
        points += [c - radius, c + radius]
    return np.concatenate(points) if points else np.zeros((0, 3))


def _camera(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Orbit centre (3,) and camera position (3,) that keep ``points`` (K, 3) in view [m].

    The camera looks at the centre of the points' bounding box from the direction ``_VIEW``,
    from the smallest distance at which every point projects inside ``_MARGIN`` of meshcat's
    frustum for a window of aspect ``_ASPECT`` (wider windows show more around it). The
    position is returned in meshcat's camera frame, which is three.js' Y-up: world
    (x, y, z) is (x, z, -y) there.
    """
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre = 0.5 * (lo + hi)
    rel = points - centre
    forward = -_VIEW
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    tan_y = _MARGIN * math.tan(math.radians(_FOV_Y / 2))
    tan_x = _ASPECT * tan_y
    distance = _MAX_DISTANCE
    for d in np.geomspace(_MIN_DISTANCE, _MAX_DISTANCE, 400):
        ray = rel - d * _VIEW
        depth = ray @ forward
        if np.all(depth > 0) and np.all(np.abs(ray @ right) <= tan_x * depth) and np.all(
            np.abs(ray @ up) <= tan_y * depth
        ):
            distance = float(d)
            break
    x, y, z = distance * _VIEW
    return centre, np.array([x, z, -y])
