"""The checker's registry walked entry by entry; the hyperbolic zero dynamics the exact planner needs;
Pinocchio's analytic derivatives against central differences."""

from __future__ import annotations

import inspect
import json

import numpy as np
import pytest

import shapeplan
from shapeplan.cli import main
from shapeplan.model.output_form import linearize
from shapeplan.properties import (PLANNER_PROPERTIES, PROPERTY_IDS, REGISTRY, applicable_properties, check,
                                  required_properties)
from shapeplan.planning.trajectories import paper_motion
from conftest import FIXTURES
from test_properties import cartpole

HANGING = FIXTURES / "hanging" / "pendulum_sphere.urdf"
#: Pendulum COM below the ball centre in the fixture [m].
HANGING_DROP = 0.08


@pytest.fixture(scope="module")
def hanging():
    return shapeplan.load(HANGING)


def test_registry_entries_are_complete():
    assert PROPERTY_IDS == tuple(REGISTRY)
    assert PROPERTY_IDS[:12] == ("kinetic_symmetry", "i", "ii", "iii", "iv", "v", "vi", "vii", "viii", "ix", "x", "xi")
    assert "hyperbolic" in REGISTRY
    for pid, prop in REGISTRY.items():
        assert prop.id == pid
        assert prop.title.strip(), pid
        doc = inspect.getdoc(prop.decide)
        assert doc and len(doc) > 20, f"property {pid} has no docstring"
        assert set(prop.needed_by) <= {"exact", "paper"}, pid
    assert PLANNER_PROPERTIES == PROPERTY_IDS[:9]
    assert required_properties("exact") == PLANNER_PROPERTIES + ("hyperbolic", "plane_symmetry", "pitch_hyperbolic")
    assert required_properties("paper") == PLANNER_PROPERTIES


@pytest.mark.parametrize("name", shapeplan.bundled_robots())
def test_every_registered_property_gives_evidence(bundled, name):
    system = bundled(name)
    report = check(system)
    assert [p.id for p in report.properties] == list(applicable_properties(system))
    for p in report.properties:
        assert p.holds and p.reason == "", (name, p.id, p.reason)
        assert p.evidence["headline"] in p.evidence, (name, p.id)
        assert np.isfinite(p.tolerance)
    json.dumps(report.to_dict())  # the evidence is JSON as it stands


def test_every_failure_has_a_reason(tmp_path, hanging):
    systems = [
        hanging,
        shapeplan.load(cartpole(tmp_path, slide="1 0 0.3")),
        shapeplan.load("cartpole", actuated=["pole"]),
    ]
    failed = set()
    for system in systems:
        for p in check(system).failing():
            assert len(p.reason) > 20, (system.name, p.id)
            assert p.evidence["headline"] in p.evidence, (system.name, p.id)
            failed.add(p.id)
    assert {"hyperbolic", "iii", "i"} <= failed


def test_hanging_body_fails_exactly_hyperbolic(hanging):
    report = check(hanging)
    assert [p.id for p in report.failing()] == ["hyperbolic"]
    p = report["hyperbolic"]
    assert p.evidence["com_height_m"] == pytest.approx(-HANGING_DROP, abs=1e-12)
    rates = np.array(p.evidence["rates"])
    assert np.all(rates < 0)  # signed: an oscillation, no unstable rate
    # the rates are the stable inversion's own: sign(mu) sqrt|mu| of -A0^-1 G0
    np.testing.assert_allclose(rates, linearize(hanging).rates, rtol=1e-12)
    assert "the body hangs below the output link 'ball_center'" in p.reason
    assert "0.08 m below it" in p.reason
    assert "its zero dynamics are not hyperbolic: no unstable rate" in p.reason
    assert "exact planner" in p.reason


def test_hanging_body_upright_twin_is_hyperbolic(write_urdf):
    # The same file with the pendulum's COM above the ball centre passes, with lambda > 0.
    text = HANGING.read_text().replace('xyz="0 0 -0.08"', 'xyz="0 0 0.08"')
    sidecar = HANGING.with_name("pendulum_sphere.shapeplan.toml").read_text()
    upright = shapeplan.load(write_urdf(text, "pendulum_sphere.urdf", sidecar))
    p = check(upright)["hyperbolic"]
    assert p.holds
    assert p.evidence["com_height_m"] == pytest.approx(HANGING_DROP, abs=1e-12)
    assert min(p.evidence["rates"]) > 0


def test_cli_check_hanging_body_exits_1(capsys):
    assert main(["check", str(HANGING)]) == 1
    out = capsys.readouterr().out
    assert "hyperbolic  FAILS" in out
    assert "the body hangs below" in out
    assert main(["check", str(HANGING), "--json"]) == 1
    data = json.loads(capsys.readouterr().out)
    entry = {p["id"]: p for p in data["properties"]}["hyperbolic"]
    assert entry["holds"] is False and "not hyperbolic" in entry["reason"]


def test_exact_plan_of_a_hanging_body_is_refused(hanging):
    with pytest.raises(shapeplan.PropertyError, match=r"property \(hyperbolic\).*the exact planner needs it"):
        shapeplan.plan(hanging, paper_motion("line"), "exact")


@pytest.mark.parametrize("name", shapeplan.bundled_robots())
def test_analytic_derivatives_match_central_differences(bundled, name):
    system = bundled(name)
    rng = np.random.default_rng(7)
    q = rng.uniform(-0.3, 0.3, system.n)
    h = 1e-6
    E = np.eye(system.n)
    fd_G = np.stack([(system.gravity(q + h * e)[0] - system.gravity(q - h * e)[0]) / (2 * h) for e in E], axis=1)
    fd_M = np.stack([(system.mass_matrix(q + h * e)[0] - system.mass_matrix(q - h * e)[0]) / (2 * h) for e in E])
    dG, dM = system.gravity_jacobian(q)[0], system.mass_derivatives(q)[0]
    # central differences with h = 1e-6 are good to ~1e-9 relative
    assert np.abs(dG - fd_G).max() <= 1e-8 * np.abs(dG).max()
    assert np.abs(dM - fd_M).max() <= 1e-8 * np.abs(dM).max()
    # the output map's C (frame Jacobian) against differences of the output point
    fd_C = np.stack([(system.output_point(q + h * e)[0] - system.output_point(q - h * e)[0]) / (2 * h)
                     for e in E], axis=1)
    if system.output_nonlinearity <= 1e-9:
        rows = ["xyz".index(a) for a in system.output_axes]
        np.testing.assert_allclose(system.C, fd_C[rows], atol=1e-8 * np.abs(system.C).max())


def test_paper_plan_of_a_hanging_body_runs_as_the_reason_says(hanging):
    assert "use method='paper'" in check(hanging)["hyperbolic"].reason
    p = shapeplan.plan(hanging, paper_motion("line"), "paper")
    assert p.success
    assert p.rmse_m < 1e-3  # measured 1.3e-4 m on the 2.8 m diagonal line
