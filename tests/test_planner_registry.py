"""A planner added in one place: registered here, seen by the CLI, the checker and the judge, nothing else edited.

The planner below holds the shape at the origin (it never leans): trivial, and judged like any
other, so its physical error is the whole motion it does not make. Registering it is the only
line that makes it a planner.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import shapeplan
from shapeplan.cli import main
from shapeplan.planning.planner import PlannerResult
from shapeplan.planners import PLANNERS, Planner, needed_by, register_planner, unregister_planner
from shapeplan.planning.shape_plan import PlanStatus
from shapeplan.planning.trajectories import paper_motion


def solve_upright(system, trajectory, lin, dt, stiffness=1.0):
    """Never lean: q_s = 0 on the output grid (``stiffness`` only shows that options reach the solver)."""
    t = np.linspace(0.0, trajectory.duration, int(round(trajectory.duration / dt)) + 1)
    qs = np.zeros((t.size, system.n_s))
    M_sx = system.shape_coefficients(qs, qs)[0]
    return PlannerResult(t=t, qs=qs, dqs=qs, ddqs=qs, M_sx=M_sx, desired=trajectory.derivatives(t)[:3],
                         K=np.zeros((0, system.m, system.m)), a_internal=None, periodic=trajectory.periodic,
                         status=PlanStatus.CONVERGED, code=0, message=f"held upright (stiffness {stiffness:g})",
                         iterations=0, raw=None)


@pytest.fixture
def upright():
    planner = register_planner(Planner("upright", needs=("kinetic_symmetry", "i"), solve=solve_upright,
                                       options={"stiffness": (1.0, None)}, summary="never leans (a test's planner)"))
    yield planner
    unregister_planner("upright")


def test_a_registered_planner_is_offered_checked_and_judged(upright, capsys):
    assert main(["plan", "--help"]) == 0
    assert "upright" in capsys.readouterr().out  # --method offers it, with its summary
    assert main(["check", "cartpole", "--json"]) == 0
    properties = {p["id"]: p for p in json.loads(capsys.readouterr().out)["properties"]}
    assert "upright" in properties["kinetic_symmetry"]["needed_by"] and "upright" in properties["i"]["needed_by"]
    assert "upright" not in properties["hyperbolic"]["needed_by"]
    assert main(["plan", "cartpole", "line", "--method", "upright", "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert record["method"] == "upright" and record["success"] is True
    # judged like every plan: the cart that never leans never moves, so the error is the motion's size
    # (the planar cart-pole tracks the x component of the line (0, 0) -> (2, 2): 2 m at the end)
    assert record["rmse_m"] > 0.5 and record["max_error_m"] == pytest.approx(2.0, rel=1e-9)
    p = shapeplan.plan(shapeplan.load("cartpole"), paper_motion("line"), "upright", stiffness=3.0)
    assert p.message == "held upright (stiffness 3)" and p.extra["options"] == {"stiffness": 3.0}


def test_its_options_are_its_own(upright):
    system = shapeplan.load("cartpole")
    with pytest.raises(shapeplan.InputError, match=r"the upright planner takes no option 'maps' \(its options: "
                                                   r"stiffness\)"):
        shapeplan.plan(system, paper_motion("line"), "upright", maps="free")
    with pytest.raises(shapeplan.InputError, match=r"the exact planner takes no option 'stiffness'"):
        shapeplan.plan(system, paper_motion("line"), "exact", stiffness=2.0)


def test_unregistered_it_is_gone(capsys):
    assert "upright" not in PLANNERS and needed_by("i") == ("exact", "paper")
    assert main(["plan", "cartpole", "line", "--method", "upright"]) == 2
    assert "invalid choice: 'upright'" in capsys.readouterr().err
