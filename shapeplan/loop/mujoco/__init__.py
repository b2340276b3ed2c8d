"""MuJoCo as a second plant: the System's robot compiled by MuJoCo from its URDF, run by the same controller.

:func:`shapeplan.loop.simulation.simulate` with ``engine="mujoco"`` runs here. A robot that
balances on a ball or wheels is a free body standing on a floor plane, its rolling left to
MuJoCo's contact (:mod:`.free_body` writes the URDF of that body; :mod:`.scene` compiles it with
the floor, the contact's friction and the motors); a cart keeps its rail. Every control period
the loop (:mod:`.run`) reads MuJoCo's state into the System's coordinates (:mod:`.state`), steps
:class:`~shapeplan.loop.controller.Controller`, and holds the inputs over the period's MuJoCo
steps; :mod:`.slip` measures what the contact did that rolling without slip does not. A
two-wheeler's plan in the plane runs the same way in :mod:`.differential`, its state read in the
drive's coordinates (:mod:`.differential_state`) and its path follower
(:class:`~shapeplan.loop.differential_controller.DifferentialController`) driving each wheel's motor.

``mujoco`` is an optional dependency (``pip install 'shapeplan[mujoco]'``), imported when a run
needs it (:func:`require_mujoco`), never at import time.

May import: :mod:`shapeplan.model`, :mod:`shapeplan.planning`, the loop floor's own modules and
the shared modules at the top; nothing above the loop floor.
"""

from __future__ import annotations

import importlib

from ...errors import InputError

__all__ = ["INSTALL_HINT", "require_mujoco"]

#: What to run when ``mujoco`` is missing.
INSTALL_HINT = "pip install 'shapeplan[mujoco]'"


def require_mujoco():
    """The ``mujoco`` module; InputError (``option="engine"``) with the install command when it is not installed."""
    try:
        return importlib.import_module("mujoco")
    except ImportError as exc:
        raise InputError(f"engine='mujoco' needs the mujoco package ({exc}): {INSTALL_HINT}", option="engine") from None
