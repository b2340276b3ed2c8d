"""The input delay: a command computed at t_k acts from t_k + delay, exactly, on both plants and in studies."""

from __future__ import annotations

import functools
import json
import pickle
from dataclasses import replace

import numpy as np
import pytest

import shapeplan
from shapeplan.errors import InputError
from shapeplan.loop.controller import Controller
from shapeplan.loop.delay import DelayLine
from shapeplan.loop.plant import Plant
from shapeplan.loop.robustness import Study, run_trial, summarize
from shapeplan.loop.simulation import Push
from shapeplan.validation import MAX_DELAY_S

from conftest import bundled_system, run_cli

DT = 0.002  # simulate's default control period [s]


@functools.lru_cache(maxsize=None)
def line(robot: str):
    system = bundled_system(robot)
    return system, shapeplan.plan(system, shapeplan.paper_motion("line"), motion="line")


def open_loop(system):
    """Controllers that command the plan's feed-forward alone: no feedback gain, no disturbance estimate."""
    from shapeplan.loop.control import design_controllers

    balancing, tracking = design_controllers(system)
    return replace(balancing, K=np.zeros_like(balancing.K)), replace(tracking, kp=0.0, kd=0.0, observer=None)


# --- the delay line ---


def test_a_command_arrives_whole_periods_and_a_rest_later():
    line_ = DelayLine(0.005, DT, np.array([-1.0]))
    assert line_.whole == 2 and line_.offset == pytest.approx(0.001, abs=1e-15)
    pairs = [line_.push(np.array([float(k)])) for k in range(5)]
    # period k holds command k - 3 until t_k + 1 ms and command k - 2 after it; before them the initial input
    assert [(float(h[0]), float(a[0])) for h, a in pairs] == [(-1, -1), (-1, -1), (-1, 0), (0, 1), (1, 2)]


@pytest.mark.parametrize("delay, steps, step, runs", [
    (0.0, 1, DT, ((1, DT, 1),)),
    (0.004, 1, DT, ((1, DT, 1),)),  # two whole periods: no switch inside one
    (0.006, 2, 0.001, ((2, 0.001, 1),)),  # 0.006 / 0.002 is 2.9999999999999996 in floats: still whole
    (0.005, 1, DT, ((1, 0.001, 0), (1, 0.001, 1))),
    (0.005, 2, 0.001, ((1, 0.001, 0), (1, 0.001, 1))),  # on a MuJoCo step boundary
    (0.0033, 2, 0.001, ((1, 0.001, 0), (1, 0.0003, 0), (1, 0.0007, 1))),  # inside the second step
])
def test_a_period_is_cut_at_the_switch_into_held_runs(delay, steps, step, runs):
    got = DelayLine(delay, DT, np.zeros(1)).schedule(steps, step)
    assert [(c, w) for c, _, w in got] == [(c, w) for c, _, w in runs]
    np.testing.assert_allclose([length for _, length, _ in got], [length for _, length, _ in runs], rtol=0,
                               atol=1e-15)
    assert sum(c * length for c, length, _ in got) == pytest.approx(DT, rel=1e-14)


# --- the loop ---


@pytest.mark.parametrize("engine", ["pinocchio", "mujoco"])
def test_no_delay_is_bit_for_bit_the_loop_without_one(engine):
    pytest.importorskip("mujoco") if engine == "mujoco" else None
    system, plan = line("cartpole")
    kwargs = dict(duration=0.4, mismatch=0.1, noise=1e-4, pushes=[Push(float(plan.t[0]) + 0.1, (0.05,))],
                  engine=engine)
    a, b = shapeplan.simulate(system, plan, **kwargs), shapeplan.simulate(system, plan, delay=0.0, **kwargs)
    for name in ("q", "dq", "tau", "error"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert a.delay_s == b.delay_s == 0.0 and a.summary()["delay_s"] == 0.0


@pytest.mark.parametrize("engine", ["pinocchio", "mujoco"])
@pytest.mark.parametrize("delay", [0.006, 0.005, 0.0033])
def test_the_applied_input_is_the_command_shifted_by_the_delay(engine, delay):
    # open loop, the command at t_k is the plan's feed-forward there: the input applied from t_k on is the
    # command of the last t_i with t_i + delay <= t_k, the plan's first input before any arrived
    pytest.importorskip("mujoco") if engine == "mujoco" else None
    system, plan = line("cartpole")
    run = dict(duration=0.2, controllers=open_loop(system), torque_limit=float("inf"), engine=engine)
    commanded = shapeplan.simulate(system, plan, **run)
    T = commanded.t[:-1]
    feed_forward = plan.sample(T)["tau"]
    np.testing.assert_allclose(commanded.tau[:-1], feed_forward, rtol=0, atol=1e-12)  # the premise: open loop
    delayed = shapeplan.simulate(system, plan, delay=delay, **run)
    source = np.floor((T - T[0] - delay) / DT + 1e-9)  # index of the command acting from t_k on
    expected = np.where(source[:, None] >= 0, plan.sample(T[0] + DT * np.maximum(source, 0))["tau"],
                        feed_forward[0])
    np.testing.assert_allclose(delayed.tau[:-1], expected, rtol=0, atol=1e-12)
    assert (source < 0).sum() == int(np.ceil(delay / DT - 1e-9))  # the periods before the first arrival


def _reference(system, plan, delay: float, duration: float, impulse: float, push_at: float, fine: int = 4):
    """The closed loop written out on the public API, the plant stepped ``fine`` times a period (the switch on
    a fine step): q (K + 1, n) at the control instants."""
    plant, controller = Plant(system.perturbed(mass=1.2, inertia=1.2, com=1.2)), Controller(system, plan)
    h, lag = DT / fine, round(delay / (DT / fine))
    assert abs(lag * h - delay) < 1e-15
    q, dq = plan.q[0].copy(), plan.dq[0].copy()
    t0 = float(plan.t[0])
    start = np.clip(plan.sample([t0])["tau"][0], -controller.torque_limits, controller.torque_limits)
    commands, Q = [], [q]
    for k in range(round(duration / DT)):
        t = t0 + k * DT
        if abs(t - push_at) < DT / 2:
            dq = plant.push(q, dq, np.array([impulse]))
        commands.append(controller.step_coordinates(t, q, dq))
        for i in range(fine):
            c = (k * fine + i - lag) // fine  # the command acting on this fine step
            q, dq = plant.step(q, dq, commands[c] if c >= 0 else start, h)
        Q.append(q)
    return np.array(Q)


def test_a_delay_inside_a_period_matches_a_finer_reference():
    # 5 ms at a 2 ms period switches 1 ms into every period. The reference integrates at 0.5 ms, where the
    # switch is on a step: Runge–Kutta's error there is 4⁴ = 256 times smaller, so what separates the loop
    # from it is the loop's own integration error. The test: cutting the period at the switch adds no error
    # beyond that of a period without a switch (the delay-free loop against its own reference), while the
    # same comparison tells a delay a period off (4 or 6 ms) apart by far more.
    system, plan = line("cartpole")
    push_at = float(plan.t[0]) + 100 * DT  # on the control grid, as the loop computes it: 0.2 s into the run
    run = dict(duration=1.0, mismatch=0.2, pushes=[Push(push_at, (0.05,))])
    deviation = {}
    for delay, simulated in ((0.0, (0.0,)), (0.005, (0.004, 0.005, 0.006))):
        reference = _reference(system, plan, delay, 1.0, 0.05, push_at)
        for other in simulated:
            r = shapeplan.simulate(system, plan, delay=other, **run)
            assert r.q.shape == reference.shape
            deviation[delay, other] = float(np.abs(r.q - reference).max())
    integration = deviation[0.0, 0.0]  # measured 2.8e-11 (rad or m)
    assert 0 < integration < 1e-9
    assert deviation[0.005, 0.005] <= 2 * integration  # measured 1.7e-12: the split steps are shorter
    assert min(deviation[0.005, 0.004], deviation[0.005, 0.006]) > 1e4 * integration  # measured 9.7e-4


def test_mujoco_splits_the_step_a_switch_falls_in():
    # on a rail MuJoCo integrates the same equations as the Pinocchio plant (RK4, no contact), at 1 ms; a
    # 3.3 ms delay switches 0.3 ms into a MuJoCo step, so the two agree as well as without a delay only if
    # MuJoCo splits that step as the Pinocchio plant splits its period (1.3 ms + 0.7 ms)
    pytest.importorskip("mujoco")
    system, plan = line("cartpole")
    pinocchio = {d: shapeplan.simulate(system, plan, delay=d, duration=8.0) for d in (0.0, 0.0033)}
    gap = {}
    for delay, compared in ((0.0, 0.0), (0.0033, 0.0033), (0.003, 0.0033)):
        mj_run = shapeplan.simulate(system, plan, delay=delay, engine="mujoco", duration=8.0)
        assert mj_run.summary()["delay_s"] == delay
        gap[delay] = float(np.abs(mj_run.q - pinocchio[compared].q).max())
    assert gap[0.0] < 1e-11  # measured 3.0e-13 (rad or m)
    assert gap[0.0033] <= 2 * gap[0.0]  # measured 2.8e-14
    assert gap[0.003] > max(1e-8, 1e4 * gap[0.0033])  # a delay rounded to MuJoCo's step: measured 1.8e-7


# --- every bundled robot ---


#: Largest error over the last 20 % of the line [m] at no delay and at 5 ms, as measured.
FIVE_MS = {"ballbot": (1.623e-07, 6.574e-07), "cartpole": (1.872e-07, 1.684e-06),
           "cartpole3d": (2.648e-07, 2.382e-06), "wheeled_pendulum": (3.563e-07, 8.403e-07)}


@pytest.mark.parametrize("robot", sorted(FIVE_MS))
def test_five_ms_keeps_every_bundled_robot_on_its_line(robot):
    system, plan = line(robot)
    prompt, late = shapeplan.simulate(system, plan), shapeplan.simulate(system, plan, delay=0.005)
    assert prompt.tracked and late.tracked and late.balanced
    growth = late.tail_max_error_m - prompt.tail_max_error_m
    # the feed-forward arriving 5 ms late leaves an error of micrometres at rest, growing with the delay
    assert 2e-7 < growth < 5e-6, growth
    np.testing.assert_allclose([prompt.tail_max_error_m, late.tail_max_error_m], FIVE_MS[robot], rtol=0.05)
    assert late.max_error_m < prompt.max_error_m + 1e-6
    assert abs(late.max_shape_rad - prompt.max_shape_rad) < 1e-3  # the same lean, within a milliradian


# --- studies ---


def test_a_study_carries_its_delay_to_every_trial_and_its_summary():
    study = Study("cartpole", trials=2, motions=("line",), duration=0.6, push_max=0.0, noise=0.0, delay=0.005)
    assert pickle.loads(pickle.dumps(study)).delay == 0.005  # what a worker process or a Dask worker receives
    lines = [run_trial(study, i) for i in range(2)]
    assert [r["delay_s"] for r in lines] == [0.005, 0.005] and all(r["error"] is None for r in lines)
    system, plan = line("cartpole")
    mismatch = lines[1]["inputs"]["mismatch"]
    direct = shapeplan.simulate(system, plan, duration=0.6, mismatch=tuple(mismatch), delay=0.005)
    assert lines[1]["max_error_m"] == direct.max_error_m
    assert lines[1]["max_error_m"] != shapeplan.simulate(system, plan, duration=0.6, mismatch=tuple(mismatch)).max_error_m
    assert summarize(lines)["delay_s"] == 0.005


@pytest.mark.parametrize("delay, duration, match", [
    (-0.001, None, "finite time >= 0"), (float("nan"), None, "finite time >= 0"), ("5ms", None, "a time in"),
    (2.0, None, "longer than 1 s"), (0.5, 0.4, "not shorter than the 0.4 s"),
])
def test_unusable_delays_are_refused_naming_the_option(delay, duration, match):
    with pytest.raises(InputError, match=match) as caught:
        Study("cartpole", trials=1, motions=("line",), duration=duration, delay=delay)
    assert caught.value.option == "delay"
    system, plan = line("cartpole")
    with pytest.raises(InputError, match=match):
        shapeplan.simulate(system, plan, duration=duration, delay=delay)


# --- the command line ---


def test_simulate_json_records_the_delay():
    # (a study's JSON is its summary, which records the trials' delay: the study test above)
    done = run_cli("simulate", "cartpole", "line", "--duration", "0.5", "--delay", "0.005", "--json")
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["delay_s"] == 0.005
    said = run_cli("simulate", "cartpole", "line", "--duration", "0.5", "--delay", "0.005")
    assert "every input reached the actuators 5 ms after it was computed" in said.stdout


@pytest.mark.parametrize("command", [["simulate", "cartpole", "line"],
                                     ["robustness", "cartpole", "--motion", "line", "--trials", "1", "--out"]])
@pytest.mark.parametrize("value, message", [
    ("-0.005", "--delay: delay must be a finite time >= 0 [s]"), ("soon", "argument --delay: invalid float value"),
    ("inf", "--delay: delay must be a finite time >= 0 [s]"), ("30", f"longer than {MAX_DELAY_S:g} s"),
    ("0.8", "not shorter than the 0.5 s simulated"),
])
def test_a_bad_delay_exits_2_with_the_reason(tmp_path, command, value, message):
    out = tmp_path / "study.jsonl"
    done = run_cli(*command, *([str(out)] if command[-1] == "--out" else []), "--duration", "0.5", "--delay", value)
    assert done.returncode == 2
    assert message in done.stderr and "Traceback" not in done.stderr
    assert not out.exists()  # refused before any work
