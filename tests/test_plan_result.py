"""plan() reads validate -> dispatch -> judge; both methods give one result type with a status enum."""

from __future__ import annotations

import functools
import warnings

import numpy as np
import pytest

from shapeplan.planning import planner
from shapeplan.planning.inversion import InversionResult, solve_stable_inversion
from shapeplan.planning.paper_method import PaperFit
from shapeplan.planning.planner import PlannerResult, plan
from shapeplan.planners import PLANNERS, solver_of
from shapeplan.planning.shape_plan import PlanStatus, ShapePlan
from shapeplan.planning.trajectories import paper_motion


@pytest.mark.parametrize(("method", "raw_type"), [("exact", InversionResult), ("paper", PaperFit)])
def test_both_methods_return_one_result_type(bundled, method, raw_type):
    system = bundled("cartpole")
    assert {"exact", "paper"} <= set(PLANNERS)
    from shapeplan.model.output_form import output_linearization

    result = solver_of(PLANNERS[method])(system, paper_motion("line").select([0]), output_linearization(system), 0.01)
    assert isinstance(result, PlannerResult)
    assert isinstance(result.raw, raw_type)
    assert result.status is PlanStatus.CONVERGED
    N = result.t.size
    assert result.qs.shape == result.dqs.shape == result.ddqs.shape == (N, system.n_s)
    assert result.desired.shape == (3, N, 1)


@pytest.mark.parametrize("method", ["exact", "paper"])
def test_plan_records_the_status(bundled, method, tmp_path):
    p = plan(bundled("cartpole"), paper_motion("line"), method)
    assert p.outcome is PlanStatus.CONVERGED and p.success
    assert p.rmse_m < 0.05  # cart line: exact ~1e-8 m, paper ~1e-2 m
    loaded = ShapePlan.load(p.save(tmp_path / "p.npz"))
    assert loaded.outcome is PlanStatus.CONVERGED
    assert loaded.rmse_m == p.rmse_m and np.array_equal(loaded.q_s, p.q_s)


def test_iteration_limit_is_a_status_not_an_error(bundled, monkeypatch):
    monkeypatch.setattr(planner, "solve_stable_inversion", functools.partial(solve_stable_inversion, max_iter=1))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p = plan(bundled("cartpole"), paper_motion("line"), "exact")
    assert p.outcome is PlanStatus.ITERATION_LIMIT
    assert not p.success and p.status == 1
    assert "iteration limit" in p.message


def test_outcome_of_an_older_file_follows_success(bundled, tmp_path):
    p = plan(bundled("cartpole"), paper_motion("line"), "paper")
    fields = {f: getattr(p, f) for f in p.__dataclass_fields__ if f != "outcome"}
    assert ShapePlan(**fields).outcome is PlanStatus.CONVERGED
    assert ShapePlan(**{**fields, "success": False}).outcome is PlanStatus.ITERATION_LIMIT
    assert ShapePlan(**fields, outcome="failed").outcome is PlanStatus.FAILED
