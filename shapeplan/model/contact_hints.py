"""What an error about the ground contact tells the user to do.

Where their sidecar goes (beside the URDF, or a file of their own for one :func:`installed` in a
package), the ``[ground]`` table to add to it, and what a Gazebo plugin says about the wheels,
each reading weighed against the wheels' own inertia (plugin labels are sometimes wrong).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pinocchio as pin

from .contact_shapes import _tree, wheel_like
from .free_root import FreeRoot
from .parsed_urdf import Description
from .spec import SPEC_SUFFIX

__all__ = ["installed"]


def _sidecar_name(description: Description) -> str:
    """Where the user puts a sidecar: beside their URDF, or their own file (--spec) for an installed one."""
    if description.path is None:
        return f"the sidecar ({SPEC_SUFFIX})"
    name = description.path.name
    stem = name[: -len(".urdf")] if name.lower().endswith(".urdf") else description.path.stem
    if installed(description.path):
        return (f"a sidecar file of your own (say {stem}{SPEC_SUFFIX}) given with --spec FILE (spec= in Python): the "
                "URDF belongs to an installed package")
    return stem + SPEC_SUFFIX


def installed(path) -> bool:
    """Whether ``path`` lies in an installed package (site-packages, a cmeel prefix, the bundled robots) or a
    folder this user cannot write."""
    path = Path(path).resolve()
    parts = set(path.parts)
    if parts & {"site-packages", "dist-packages", "cmeel.prefix", "_robots"}:
        return True
    return not os.access(path.parent, os.W_OK)


def _add_ground_hint(description: Description) -> str:
    return (f'add [ground] link = "...", radius = ..., kind = "ball" | "wheel" to '
            f"{_sidecar_name(description)}{_plugin_hint(description)}")


def _plugin_hint(description: Description) -> str:
    """What a Gazebo plugin says about the wheels, each reading checked against the wheels' inertia.

    Plugin labels are sometimes wrong (a "diameter" that is a radius), so both readings of each
    number are weighed: a wheel of mass m and spin inertia I has a radius of at least sqrt(I / m)
    (all its mass on the rim), sqrt(2 I / m) for a uniform disc.
    """
    said, values = [], []
    for el in _tree(description).iter():
        tag = el.tag.lower().replace("_", "") if isinstance(el.tag, str) else ""
        if tag in ("wheelradius", "wheeldiameter") and (el.text or "").strip():
            said.append(f"{el.tag} {el.text.strip()}")
            try:
                values.append((float(el.text), tag == "wheeldiameter"))
            except ValueError:
                pass
    if not said:
        return ""
    hint = f" (the file's <gazebo> plugin says {', '.join(dict.fromkeys(said))} [m]"
    bound = _wheel_radius_bounds(description)
    if bound is None or not values:
        return hint + "; no wheel inertia to check it against)"
    least, disc = bound
    readings = []
    for value, diameter in dict.fromkeys(values):
        for radius, how in ((value / 2, "as a diameter") if diameter else (value, "as a radius"),
                            (value, "as a radius, mislabelled") if diameter else (value / 2, "as a diameter, mislabelled")):
            verdict = "fits" if radius >= least * (1 - 1e-9) else "is too small"
            readings.append(f"{how}: radius {radius:.4g} m {verdict}")
    return (hint + f"; the wheels' spin inertia needs a radius of at least {least:.4g} m, a uniform disc's would be "
            f"{disc:.4g} m: {'; '.join(readings)})")


def _wheel_radius_bounds(description: Description) -> tuple[float, float] | None:
    """``(sqrt(I/m), sqrt(2 I/m))`` [m] of the heaviest wheel-joint child about its joint's axis, or ``None``."""
    best = None
    for j in description.joints.values():
        link = description.links.get(j.child)
        if not wheel_like(j) or link is None or link.inertial is None:
            continue
        inertial = link.inertial
        R = pin.rpy.rpyToMatrix(*map(float, inertial.rpy))
        axis = np.asarray(j.axis, dtype=float)
        spin = float(axis @ R @ inertial.inertia @ R.T @ axis)
        if best is None or inertial.mass > best[0]:
            best = (inertial.mass, spin)
    if best is None or not best[1] > 0.0:
        return None
    mass, spin = best
    return math.sqrt(spin / mass), math.sqrt(2.0 * spin / mass)


def _bolted_hint(free: FreeRoot) -> str:
    return (f'; if the robot is bolted to the world instead, add <link name="world"/> and a fixed joint '
            f"from it to '{free.link}'")
