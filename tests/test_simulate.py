"""Closed loop on the full dynamics: controllers designed from the System, the seed's Fig. 11."""

from __future__ import annotations

import json
import subprocess
import sys
import warnings
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

import shapeplan
from shapeplan.control import _closed_loop, design_controllers, linear_model
from shapeplan.planner import InitialStateWarning, plan
from shapeplan.rollout import Rollout
from shapeplan.simulation import Plant, Push, simulate
from shapeplan.trajectories import paper_motion

REPO = Path(__file__).resolve().parents[1]
ROBOTS = shapeplan.bundled_robots()


@lru_cache(maxsize=None)
def system(name):
    return shapeplan.load(name)


@lru_cache(maxsize=None)
def controllers(name):
    return design_controllers(system(name))


@lru_cache(maxsize=None)
def planned(name, motion):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InitialStateWarning)
        return plan(system(name), paper_motion(motion), motion=motion)


@pytest.mark.parametrize("name", ROBOTS)
def test_balancing_and_tracking_loops_are_stable(name):
    s = system(name)
    balancing, tracking = controllers(name)
    # Inner loop alone on z = (q_s, q̇_x, q̇_s): every eigenvalue in the open left half-plane.
    assert np.all(balancing.eigenvalues.real < 0)
    lin = linear_model(s)
    for factor in (0.5, 1.0, 2.0):  # the designed gain margin, recomputed here
        eig = np.linalg.eigvals(_closed_loop(lin, s, balancing.K, tracking.K0, factor * tracking.kp, factor * tracking.kd))
        assert eig.real.max() < 0, (factor, eig)
    assert tracking.gain_margin >= 2.0
    # The outer loop stays below the right-half-plane zero of lean -> output.
    assert tracking.omega < tracking.zero_rate


@pytest.mark.parametrize("name", ROBOTS)
def test_linear_model_matches_finite_differences_of_full_dynamics(name):
    s = system(name)
    lin = linear_model(s)
    plant = Plant(s)
    x = np.zeros(2 * s.n)
    h = 1e-6
    for k in range(2 * s.n):  # column k of A by central differences of the nonlinear plant
        e = np.zeros(2 * s.n)
        e[k] = h
        f = lambda z: np.concatenate([z[s.n :], plant.acceleration(z[: s.n], z[s.n :], np.zeros(s.m))])
        col = (f(x + e) - f(x - e)) / (2 * h)
        np.testing.assert_allclose(col, lin.A[:, k], atol=1e-6 * max(1.0, np.abs(lin.A).max()))


@pytest.mark.parametrize("name", ["cartpole", "wheeled_pendulum", "ballbot"])
def test_zero_input_simulation_conserves_energy(name):
    s = system(name)
    plant = Plant(s)

    def drift(h):
        q = np.zeros(s.n)
        q[s.n_x :] = 0.15  # leaning: it falls, turning potential into kinetic energy
        dq = np.full(s.n, 0.1)
        e0, worst = plant.energy(q, dq), 0.0
        for _ in range(int(round(1.0 / h))):  # 1 s with classical RK4
            q, dq = plant.step(q, dq, np.zeros(s.m), h)
            worst = max(worst, abs(plant.energy(q, dq) - e0))
        return worst, abs(e0)

    coarse, scale = drift(0.002)
    fine, _ = drift(0.001)
    # Conservative dynamics: the drift is integration error only, falling as h^4 (ratio 16).
    assert fine < 1e-7 * scale, (fine, scale)
    assert fine < coarse / 10 or coarse < 1e-10 * scale, (coarse, fine)


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("start", ["planned", "rest"])
def test_closed_loop_converges_on_the_circle(name, start):
    r = simulate(system(name), planned(name, "circle"), start=start, duration=20.0, controllers=controllers(name))
    assert r.balanced, r.message
    tail = r.t >= r.t[-1] - 5.0
    # From the planned state the plan is followed to its own accuracy; from rest the loop
    # must absorb a 0.6 m/s velocity error and converge to below 1 mm within one lap.
    assert r.error[tail].max() < (1e-4 if start == "planned" else 1e-3), r.error[tail].max()
    assert r.settle_time_s is not None and r.settle_time_s < 10.0


def test_fig11_ballbot_circle_from_rest():
    s = system("ballbot")
    r = simulate(s, planned("ballbot", "circle"), start="rest", controllers=controllers("ballbot"))
    assert r.balanced
    assert r.t[-1] - r.t[0] == pytest.approx(60.0)  # three laps by default
    assert r.settle_time_s < 10.0  # below 1 cm within 10 s
    assert r.tail_max_error_m < 1e-3  # below 1 mm over the last lap
    assert r.tail_window == "last lap" and r.tail_window_s == pytest.approx([r.t[-1] - 20.0, r.t[-1]], abs=2e-3)


def test_fig11_with_twenty_percent_model_error():
    r = simulate(system("ballbot"), planned("ballbot", "circle"), start="rest", mismatch=0.2,
                 controllers=controllers("ballbot"))
    assert r.balanced
    assert r.tail_max_error_m < 0.02


def test_large_push_is_reported_as_a_fall():
    r = simulate(system("cartpole"), planned("cartpole", "line"), pushes=[Push(1.0, (2.0,))],
                 controllers=controllers("cartpole"), duration=10.0)
    assert not r.balanced
    assert r.fell_at is not None and r.fell_at >= r.t[0] + 1.0
    assert "fell" in r.message
    assert r.t[-1] == pytest.approx(r.fell_at)


def test_small_push_is_rejected():
    r = simulate(system("cartpole"), planned("cartpole", "line"), pushes=[Push(-5.0, (0.05,))],
                 controllers=controllers("cartpole"))
    assert r.balanced
    assert r.tail_max_error_m < 0.01


def test_simulation_is_deterministic_for_a_seed():
    kwargs = dict(noise=1e-3, duration=3.0, controllers=controllers("cartpole"))
    a = simulate(system("cartpole"), planned("cartpole", "line"), seed=7, **kwargs)
    b = simulate(system("cartpole"), planned("cartpole", "line"), seed=7, **kwargs)
    c = simulate(system("cartpole"), planned("cartpole", "line"), seed=8, **kwargs)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.tau, b.tau)
    assert not np.array_equal(a.q, c.q)


def test_rollout_round_trip(tmp_path):
    r = simulate(system("cartpole"), planned("cartpole", "line"), duration=1.0, controllers=controllers("cartpole"))
    back = Rollout.load(r.save(tmp_path / "r.npz"))
    for f in r.__dataclass_fields__:
        a, b = getattr(r, f), getattr(back, f)
        if isinstance(a, np.ndarray):
            assert np.array_equal(a, b) and a.dtype == b.dtype
        else:
            assert a == b, f
    assert back.configurations(system("cartpole")).shape == (r.t.size, system("cartpole").model.nq)


def test_torque_limit_is_respected():
    r = simulate(system("ballbot"), planned("ballbot", "circle"), start="rest", duration=5.0, torque_limit=8.0,
                 controllers=controllers("ballbot"))
    assert np.abs(r.tau).max() <= 8.0 + 1e-12


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="start must be one of planned, rest"):
        simulate(system("cartpole"), planned("cartpole", "line"), start="moving")
    with pytest.raises(ValueError, match="not 'ballbot'"):
        simulate(system("ballbot"), planned("cartpole", "line"))


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "shapeplan", "simulate", *args], capture_output=True, text=True,
                          cwd=REPO, timeout=300)


def test_cli_simulate_json():
    result = run_cli("cartpole", "line", "--json", "--duration", "4")
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert set(data) >= {"robot", "motion", "method", "start", "balanced", "message", "fell_at_s", "duration_s",
                         "rmse_m", "max_error_m", "final_error_m", "tail_max_error_m", "tail_window_s", "tail_window",
                         "settle_time_s", "max_shape_rad", "max_torque", "torque_units", "sim_wall_s"}
    assert data["balanced"] is True and data["start"] == "planned"


def test_cli_simulate_fall_exits_1():
    result = run_cli("cartpole", "line", "--push", "1,2.0", "--duration", "10")
    assert result.returncode == 1
    assert "fell" in result.stdout


def test_cli_simulate_bad_push_exits_2():
    result = run_cli("cartpole", "line", "--push", "soon")
    assert result.returncode == 2
    assert "--push" in result.stderr and "Traceback" not in result.stderr
