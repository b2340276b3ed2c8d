"""Closed loop on the full dynamics: controllers designed from the System, the seed's Fig. 11."""

from __future__ import annotations

import json
import warnings
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

import shapeplan
from shapeplan.loop.control import _closed_loop, design_controllers, linear_model
from shapeplan.planning.planner import InitialStateWarning, plan
from shapeplan.loop.rollout import Rollout
from shapeplan.loop.plant import Plant
from shapeplan.loop.simulation import Push, simulate
from shapeplan.planning.trajectories import paper_motion

REPO = Path(__file__).resolve().parents[1]
ROBOTS = shapeplan.bundled_robots()


@lru_cache(maxsize=None)
def system(name):
    return shapeplan.load(name, drive="planar")  # a two-wheeler along its heading: tests/test_differential.py steers it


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
    from conftest import run_cli as run

    return run("simulate", *args)  # in-process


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


# ---------------------------------------------------------------- torque limits and the disturbance estimate


def test_effort_limits_come_from_the_urdf():
    # ballbot.urdf: effort 20 N·m on ball_ry/lean_y and ball_rx/lean_x, the joints each sidecar motor acts on
    np.testing.assert_array_equal(system("ballbot").effort_limits, [20.0, 20.0])
    np.testing.assert_array_equal(system("cartpole").effort_limits, [10.0])  # the slider's effort [N]
    np.testing.assert_array_equal(system("wheeled_pendulum").effort_limits, [10.0])


def test_effort_limit_of_a_motor_on_several_joints(tmp_path):
    # The motor applies 2 τ to the wheel (effort 10) and -τ to the body (effort 10): |2 τ| <= 10 binds.
    src = REPO / "robots" / "wheeled_pendulum"
    (tmp_path / "wheeled_pendulum.urdf").write_text((src / "wheeled_pendulum.urdf").read_text())
    sidecar = (src / "wheeled_pendulum.shapeplan.toml").read_text()
    assert "joints = { wheel = 1.0, lean = -1.0 }" in sidecar
    (tmp_path / "wheeled_pendulum.shapeplan.toml").write_text(
        sidecar.replace("joints = { wheel = 1.0, lean = -1.0 }", "joints = { wheel = 2.0, lean = -1.0 }"))
    np.testing.assert_array_equal(shapeplan.load(tmp_path / "wheeled_pendulum.urdf").effort_limits, [5.0])


def test_fig11_converges_under_the_motor_rating():
    # The seed's Fig. 11 run asks for 29.9 N·m at the start, against the ballbot's 20 N·m rating
    # (29.9 is a regression value of this controller design, measured by this test, not the paper's).
    r = simulate(system("ballbot"), planned("ballbot", "circle"), start="rest", duration=20.0,
                 controllers=controllers("ballbot"))
    assert r.balanced, r.message
    np.testing.assert_array_equal(r.torque_limit, [20.0, 20.0])
    assert np.abs(r.tau).max() <= 20.0 + 1e-12
    assert r.peak_demand[0] == pytest.approx(29.9, abs=0.1)  # what the controllers asked for
    assert 0.01 < r.saturated_s[0] < 0.5 and r.saturated_s[1] == 0.0
    assert r.settle_time_s < 10.0  # below 1 cm in under 10 s
    assert r.error[r.t >= r.t[-1] - 5.0].max() < 1e-4


def test_torque_limits_opt_out_and_override():
    kwargs = dict(start="rest", duration=2.0, controllers=controllers("ballbot"))
    free = simulate(system("ballbot"), planned("ballbot", "circle"), torque_limit=float("inf"), **kwargs)
    assert np.all(np.isinf(free.torque_limit)) and np.all(free.saturated_s == 0.0)
    assert free.max_torque == pytest.approx(29.9, abs=0.1)
    np.testing.assert_allclose(free.peak_demand, np.abs(free.tau).max(axis=0), rtol=1e-12)  # nothing clipped
    tight = simulate(system("ballbot"), planned("ballbot", "circle"), torque_limit=8.0, **kwargs)
    np.testing.assert_array_equal(tight.torque_limit, [8.0, 8.0])
    assert np.abs(tight.tau).max() <= 8.0 + 1e-12 and tight.peak_demand.max() > 8.0
    assert tight.saturated_s[0] > 0.1  # 2 ms per saturated period, more than 50 of them
    assert free.summary()["torque_limit"] == [None, None]
    assert tight.summary()["saturated_s"] == pytest.approx(list(tight.saturated_s))


def test_observer_loop_is_stable_nominal_and_with_model_error():
    # Every eigenvalue of the linearised loop (robot, both controllers, both filters), recomputed here:
    # nominal at half/twice the outer gains and the bandwidths, every ±20 % corner at half/twice the bandwidths.
    from shapeplan.loop.control import OBSERVER_CHECK_MISMATCH, _observer_loop

    for name in ROBOTS:
        s = system(name)
        balancing, tracking = controllers(name)
        obs = tracking.observer
        assert obs is not None, name
        assert obs.unmatched_bandwidth <= obs.matched_bandwidth <= tracking.zero_rate
        nominal = linear_model(s)
        e = OBSERVER_CHECK_MISMATCH
        plants = [(nominal, g) for g in (0.5, 1.0, 2.0)] + [
            (linear_model(s.perturbed(mass=1 + a, inertia=1 + b, com=1 + c)), 1.0)
            for a in (-e, e) for b in (-e, e) for c in (-e, e)]
        for plant, g in plants:
            for f in (0.5, 1.0, 2.0):
                loop = _observer_loop(nominal, plant, s, balancing.K, tracking.K0, g * tracking.kp, g * tracking.kd,
                                      obs.torque_map, obs.lean_map, f * obs.matched_bandwidth,
                                      f * obs.unmatched_bandwidth)
                assert np.linalg.eigvals(loop).real.max() < 0, (name, g, f)


def test_observer_estimates_a_constant_generalized_force():
    # The filters follow a constant residual exactly (unit DC gain) and a ramp without lag.
    obs = controllers("ballbot")[1].observer
    d = np.array([1.0, -2.0, 0.5, 0.25])
    state = obs.initial_state()
    for _ in range(int(60.0 / 0.002)):
        state = obs.update(state, d, 0.002)
    np.testing.assert_allclose(state[[0, 2]], [d, d], rtol=1e-6)
    np.testing.assert_allclose(obs.torque(state), -np.linalg.pinv(system("ballbot").F) @ d, rtol=1e-6)


def test_nominal_tracking_stays_exact_with_the_observer():
    r = simulate(system("ballbot"), planned("ballbot", "circle"), duration=20.0, controllers=controllers("ballbot"))
    assert r.error.max() <= 1e-5, r.error.max()


def test_model_error_leaves_no_offset_on_the_circle_from_rest():
    # Fig. 11 with 20 % model error: the PD alone left 7.3 mm over the last lap; with the
    # disturbance estimate it is below 2 mm (1.6 mm measured, benchmarks/fig11.py).
    r = simulate(system("ballbot"), planned("ballbot", "circle"), start="rest", duration=40.0, mismatch=0.2,
                 controllers=controllers("ballbot"))
    assert r.balanced, r.message
    assert r.tail_window == "last lap"
    assert r.tail_max_error_m < 2e-3, r.tail_max_error_m


def test_cli_torque_limit_flags():
    default = json.loads(run_cli("cartpole", "line", "--json", "--duration", "2").stdout)
    assert default["torque_limit"] == [10.0]  # cartpole.urdf's slider effort [N]
    opted_out = json.loads(run_cli("cartpole", "line", "--json", "--duration", "2", "--no-torque-limits").stdout)
    assert opted_out["torque_limit"] == [None] and opted_out["saturated_s"] == [0.0]
    override = json.loads(run_cli("cartpole", "line", "--json", "--duration", "2", "--torque-limit", "0.5").stdout)
    assert override["torque_limit"] == [0.5] and override["peak_demand"][0] >= override["max_torque"]


def test_rollout_figure_shades_the_saturated_periods():
    import matplotlib

    matplotlib.use("Agg")
    from shapeplan.view.plots import _saturated_spans, plot_rollout

    r = simulate(system("ballbot"), planned("ballbot", "circle"), start="rest", duration=1.0, torque_limit=8.0,
                 controllers=controllers("ballbot"))
    spans = _saturated_spans(r)
    # the spans cover exactly the control periods with an input at its limit
    assert sum(b - a for a, b in spans) == pytest.approx(np.sum((np.abs(r.tau) >= 8.0).any(axis=1)) * 0.002, abs=1e-9)
    assert sum(b - a for a, b in spans) >= r.saturated_s.max() - 1e-9
    fig = plot_rollout(r, system("ballbot"))
    assert "at torque limit" in [text.get_text() for text in fig.axes[2].get_legend().get_texts()]
    free = simulate(system("ballbot"), planned("ballbot", "circle"), start="rest", duration=0.2,
                    torque_limit=float("inf"), controllers=controllers("ballbot"))
    assert _saturated_spans(free) == []
