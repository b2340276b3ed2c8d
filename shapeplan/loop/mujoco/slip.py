"""What the contact did that rolling without slip does not: the contact point's speed and the drift.

For each collision shape of the ball or wheels, at its centre ``c`` with angular velocity ``ω``
(MuJoCo's, after ``mj_forward``), sampled once a control period:

* the contact point's velocity: the shape's material point below its centre, at the depth the
  soft contact lets it sink (``c − c_z e_z``): ``v_c − c_z ω × e_z``, horizontal part; rolling
  without slip keeps it zero;
* the drift: ``∫ (v_c − r ω × e_z) dt`` (trapezoid rule over the samples), horizontal part: the
  centre's displacement minus ``r`` times the rolling, with ``r`` the nominal radius. It grows
  where the contact slips, and where the contact's depth makes the rolling radius smaller than
  ``r``.
"""

from __future__ import annotations

import math

import numpy as np

from . import require_mujoco
from .scene import Scene

__all__ = ["SlipMeter"]


class SlipMeter:
    """The largest contact-point speed and the drift of ``scene``'s ball or wheels over a run.

    Attributes:
        max_speed_m_s: Largest horizontal contact-point speed so far [m/s], over the shapes.
        drift: Drift of each collision shape [m], (g, 2) (x, y).
        max_depth_m: Largest depth a shape's centre sank below its radius [m].
    """

    def __init__(self, scene: Scene):
        self.scene = scene
        self.max_speed_m_s = 0.0
        self.max_depth_m = 0.0
        self.drift = np.zeros((len(scene.contact_geoms), 2))
        self._last: np.ndarray | None = None  # the last sample's drift rates, (g, 2)
        self._velocity = np.empty(6)

    def record(self, data, dt: float) -> None:
        """Sample ``data`` (an ``mujoco.MjData`` after ``mj_forward``), ``dt`` [s] after the last sample."""
        if not self.scene.contact_geoms:
            return
        mujoco = require_mujoco()
        scene, velocity, r = self.scene, self._velocity, self.scene.radius_m
        rates = np.empty_like(self.drift)
        for i, geom in enumerate(scene.contact_geoms):
            mujoco.mj_objectVelocity(scene.model, data, mujoco.mjtObj.mjOBJ_GEOM, geom, velocity, 0)
            wx, wy, _, vx, vy, _ = velocity.tolist()
            height = float(data.geom_xpos[geom][2])
            # (ω × e_z)[:2] = (ω_y, −ω_x)
            self.max_speed_m_s = max(self.max_speed_m_s, math.hypot(vx - height * wy, vy + height * wx))
            self.max_depth_m = max(self.max_depth_m, r - height)
            rates[i] = (vx - r * wy, vy + r * wx)
        if self._last is not None:
            self.drift += 0.5 * dt * (self._last + rates)
        self._last = rates

    @property
    def drift_m(self) -> float:
        """Largest drift over the shapes at the last sample [m]."""
        return float(np.linalg.norm(self.drift, axis=1).max(initial=0.0))
