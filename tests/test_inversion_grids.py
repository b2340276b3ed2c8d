"""The exact planner's two grids, its stopping rule and its judging pass, against slower ways of computing the same."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import shapeplan
import shapeplan.planning.inversion as inversion
from shapeplan.model.output_form import external_from_output, output_linearization
from shapeplan.planning.planner import InitialStateWarning, plan
from shapeplan.planning.trajectories import Nonic, paper_motion

ROBOTS = ("ballbot", "cartpole3d", "wheeled_pendulum", "cartpole")


@pytest.fixture(scope="module")
def ballbot():
    return shapeplan.load("ballbot")


@pytest.mark.parametrize("robot", ROBOTS)
def test_forces_along_the_output_are_the_inverse_dynamics_of_the_state_it_implies(robot):
    s = shapeplan.load(robot)
    rng = np.random.default_rng(3)
    p, N = s.C.shape[0], 9
    output = rng.normal(size=(3, N, p))
    shape = 0.2 * rng.normal(size=(3, N, s.n_s))
    q_x = [external_from_output(s, output[0], shape[0])] + [
        external_from_output(s, output[k], shape[k], position=False) for k in (1, 2)]
    direct = s.inverse_dynamics(*(np.hstack([q_x[k], shape[k]]) for k in range(3)))
    fast = s.inverse_dynamics_along_output(output, shape)
    # Same RNEA on the same state, two ways of forming it: rounding only (measured ≤ 1.8e-15).
    np.testing.assert_allclose(fast, direct, rtol=0, atol=1e-12 * max(1.0, np.abs(direct).max()))


def test_forces_along_the_output_refuse_arrays_of_the_wrong_shape(ballbot):
    with pytest.raises(ValueError, match=r"\(3, N, 2\)"):
        ballbot.inverse_dynamics_along_output(np.zeros((2, 5, 2)), np.zeros((3, 5, 2)))


@pytest.mark.parametrize("motion", ["line", "join-circle-leave"])
def test_rest_to_rest_plans_are_exact_to_the_integrators_error(ballbot, motion):
    # Where a rest-to-rest motion starts and stops the shape is only finitely smooth; gravity's
    # part linear in the shape carries that kink and stays on the fine grid. Interpolating it
    # from the 0.2 s coarse grid instead gave 3.1e-8 m (line) and 7.0e-8 m (join-circle-leave).
    p = plan(ballbot, paper_motion(motion), "exact")
    # measured 1.1e-10 m and 6.5e-11 m; the quintic integration of the desired acceleration
    # alone is 3.8e-11 m on the line at dt = 0.01 s
    assert p.rmse_m <= 5e-10
    assert p.success


def test_the_fine_grid_chord_agrees_with_the_linear_response_above_the_coarse_band(ballbot, monkeypatch):
    trajectory = paper_motion("line")
    result = inversion.solve_stable_inversion(ballbot, trajectory, output_linearization(ballbot), 0.01)
    # the shape's part above the coarse band: small, but there (measured 2.0e-8 rad)
    assert 1e-10 < result.fine_step <= inversion.FINE_STEP_MAX
    two_grids = plan(ballbot, trajectory, "exact")
    monkeypatch.setattr(inversion, "FINE_STEP_MAX", 0.0)  # always iterate on the fine grid
    fine = plan(ballbot, trajectory, "exact")
    assert fine.iterations > two_grids.iterations
    # The neglected nonlinear terms above the coarse band are second order: measured 2.2e-12 rad apart.
    np.testing.assert_allclose(two_grids.q_s, fine.q_s, rtol=0, atol=1e-10)
    assert fine.rmse_m <= 1e-10  # measured 3.8e-11 m


def test_a_fast_motion_goes_on_with_chord_iterations_on_the_fine_grid(ballbot):
    # 1 m in 2.5 s: the shape's part above the coarse band is not small, so the fine grid iterates.
    trajectory = Nonic((0.0, 0.0), (1.0, 1.0), 2.5)
    result = inversion.solve_stable_inversion(ballbot, trajectory, output_linearization(ballbot), 0.01)
    assert result.fine_step > inversion.FINE_STEP_MAX  # measured 1.2e-5 rad
    assert result.converged
    p = plan(ballbot, trajectory, "exact")
    assert p.rmse_m <= 1e-8  # measured 5.2e-9 m, with a peak lean of 5.3 degrees


@pytest.mark.parametrize("theta", [1e-4, 1e-2, 0.3])
def test_remaining_error_of_a_geometric_sequence_is_exact(theta):
    # Updates u_k = θ^k: what is left after u_k is Σ_{j>k} θ^j = u_k θ / (1 − θ).
    updates = theta ** np.arange(1, 8)
    for previous, update in zip(updates[:-1], updates[1:]):
        left = update * theta / (1 - theta)
        assert inversion.remaining_error(update, previous) == pytest.approx(left, rel=1e-12)


def test_remaining_error_without_a_contraction_is_the_update():
    assert inversion.remaining_error(1e-3, np.inf) == 1e-3  # first update: no measured contraction
    assert inversion.remaining_error(0.6, 1.0) == 0.6  # slow contraction: no extrapolation


@pytest.mark.parametrize("robot", ROBOTS)
def test_exact_plans_stay_exact_on_every_robot_and_motion(robot):
    s = shapeplan.load(robot)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InitialStateWarning)
        errors = {m: plan(s, paper_motion(m), "exact").rmse_m for m in ("line", "circle", "figure8", "join-circle-leave")}
    # measured ≤ 1.1e-10 m on all sixteen (ballbot line the largest)
    assert max(errors.values()) <= 1e-9, errors
