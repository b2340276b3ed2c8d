"""Every command takes the same robot, a saved plan runs where a plan would, and what a user sees reads right.

The CLI's loading options have one definition (``shapeplan.cli.ROBOT_OPTIONS``), walked here
over every subcommand; ``robustness`` refuses a robot as ``plan`` and ``simulate`` do, before any
worker starts; ``--plan FILE`` is checked against the robot it was planned for. Then the small
things of a user's screen: one verdict, the option given wrongly named, bad input as JSON, one
rule for output folders, tables that fit a terminal, lists that end.
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

import numpy as np
import pytest

import shapeplan
from shapeplan import cli
from shapeplan.cli import ROBOT_OPTIONS, main
from shapeplan.planning.trajectories import paper_motion
from conftest import variant_file

FIXTURES = Path(__file__).resolve().parent / "fixtures"
PYBULLET_BALLBOT = FIXTURES / "published" / "ballbot_pybullet.urdf"
TWO_WHEELER = FIXTURES / "published" / "wheeled_pendulum_gazebo.urdf"


def _run(capsys, *argv) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


# 1. Every command takes the same robot ------------------------------------------------------------

def _subcommands() -> dict[str, argparse.ArgumentParser]:
    parser = cli._parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def test_every_command_that_takes_a_robot_takes_every_loading_option():
    commands = _subcommands()
    with_robot = {name: p for name, p in commands.items()
                  if any(a.dest == "target" for a in p._actions)}
    assert set(with_robot) == {"check", "plan", "simulate", "robustness"}
    for name, parser in with_robot.items():
        flags = {flag for a in parser._actions for flag in a.option_strings}
        assert set(ROBOT_OPTIONS) <= flags, (name, set(ROBOT_OPTIONS) - flags)
        # one definition: the same help text everywhere
        helps = {a.option_strings[0]: a.help for a in parser._actions if a.option_strings
                 and a.option_strings[0] in ROBOT_OPTIONS}
        reference = {a.option_strings[0]: a.help for a in with_robot["check"]._actions if a.option_strings
                     and a.option_strings[0] in ROBOT_OPTIONS}
        assert helps == reference, name
    for name in ("simulate", "robustness"):
        flags = {flag for a in with_robot[name]._actions for flag in a.option_strings}
        assert {"--plan", "--method", "--tolerance"} <= flags, name


def test_robustness_runs_the_pybullet_ballbot_named_and_refuses_it_unnamed(tmp_path, capsys):
    out = tmp_path / "ballbot.jsonl"
    common = ["robustness", str(PYBULLET_BALLBOT), "--motion", "line", "--trials", "2", "--duration", "0.5",
              "--workers", "1", "--json"]
    code, text, _ = _run(capsys, *common, "--out", str(out), "--actuated", "ball_joint")
    assert code in (0, 1) and json.loads(text)["trials"] == 2
    records = [json.loads(line) for line in out.read_text().splitlines()]
    assert [r["error"] for r in records] == [None, None]  # each trial ran (0.5 s of a 10 s line need not track)
    # without the ball drive named: refused the way plan refuses it, before any worker, never exit 3
    code, text, err = _run(capsys, *common, "--out", str(tmp_path / "unnamed.jsonl"))
    assert code == 1
    refusal = json.loads(text)
    assert refusal["refused"] is True and refusal["property"] == "i" and refusal["success"] is False
    assert "0 inputs" in refusal["message"]
    plan_code, plan_text, _ = _run(capsys, "plan", str(PYBULLET_BALLBOT), "line", "--json")
    assert plan_code == 1 and json.loads(plan_text)["message"] == refusal["message"]
    assert not (tmp_path / "unnamed.jsonl").exists()
    assert "--actuated ball_joint" in err  # the hint names an option robustness has


def test_a_saved_plan_simulates_like_the_plan_itself(tmp_path, capsys):
    saved = tmp_path / "plans" / "line.npz"  # the folder does not exist yet: outputs create it
    args = ["cartpole", "--duration", "3", "--json"]
    assert _run(capsys, "plan", "cartpole", "line", "--out", str(saved))[0] == 0
    code, planned, _ = _run(capsys, "simulate", "cartpole", "line", *args[1:])
    code_saved, from_file, _ = _run(capsys, "simulate", "--plan", str(saved), *args)
    a, b = json.loads(planned), json.loads(from_file)
    assert code == code_saved == 0
    assert a["rmse_m"] == b["rmse_m"] and a["max_error_m"] == b["max_error_m"] and b["motion"] == "line"


def test_a_two_wheelers_saved_path_simulates_like_the_plan_and_only_on_its_drive(tmp_path, capsys):
    """A path in the plane, saved: the same rollout; refused on the planar model and on another track."""
    saved = tmp_path / "circle.npz"
    assert _run(capsys, "plan", "segway", "circle", "--out", str(saved))[0] == 0
    args = ["--duration", "2", "--json"]
    code, planned, _ = _run(capsys, "simulate", "segway", "circle", *args)
    code_saved, from_file, _ = _run(capsys, "simulate", "segway", "--plan", str(saved), *args)
    a, b = json.loads(planned), json.loads(from_file)
    assert code == code_saved == 0 and b["drive"] == "differential" and b["motion"] == "circle"
    assert a["cross_track_max_m"] == b["cross_track_max_m"] and a["max_error_m"] == b["max_error_m"]
    code, _, err = _run(capsys, "simulate", "segway", "--plan", str(saved), "--planar")
    assert code == 2 and "planned a path in the plane" in err and "without --planar" in err
    wider = variant_file(tmp_path, Path(shapeplan.__file__).resolve().parent.parent / "robots" / "segway" /
                         "segway.urdf", ('xyz="0 0.20 -0.30"', 'xyz="0 0.22 -0.30"'),
                         ('xyz="0 -0.20 -0.30"', 'xyz="0 -0.22 -0.30"'), name="segway.urdf")
    code, _, err = _run(capsys, "simulate", str(wider), "--plan", str(saved))
    assert code == 2 and "whose track differs" in err
    line = tmp_path / "line.npz"
    assert _run(capsys, "plan", "segway", "line", "--planar", "--out", str(line))[0] == 0
    code, _, err = _run(capsys, "simulate", "segway", "--plan", str(line))
    assert code == 2 and "planned along the heading alone" in err and "with --planar" in err


def test_a_saved_plan_is_refused_for_another_robot_or_loading(tmp_path, capsys):
    saved = tmp_path / "line.npz"
    assert _run(capsys, "plan", "cartpole", "line", "--out", str(saved))[0] == 0
    code, _, err = _run(capsys, "simulate", "wheeled_pendulum", "--plan", str(saved))
    assert code == 2 and "--plan:" in err and "planned for 'cartpole'" in err
    heavier = variant_file(tmp_path, FIXTURES / "published" / "cartpole_drake.urdf",
                           ('<mass value="1.0"/>', '<mass value="1.5"/>'), name="cartpole.urdf")
    code, _, err = _run(capsys, "robustness", str(heavier), "--plan", str(saved), "--trials", "1",
                        "--out", str(tmp_path / "s.jsonl"))
    assert code == 2 and "planned for 'cartpole'" in err
    code, _, err = _run(capsys, "simulate", "cartpole", "line", "--plan", str(saved))
    assert code == 2 and "drop MOTION" in err
    code, _, err = _run(capsys, "simulate", "cartpole")
    assert code == 2 and "give a MOTION to plan, or --plan FILE" in err


def test_robustness_runs_a_saved_plan(tmp_path, capsys):
    saved = tmp_path / "circle.npz"
    assert _run(capsys, "plan", "cartpole", "circle", "--out", str(saved))[0] == 0
    out = tmp_path / "study.jsonl"
    code, text, _ = _run(capsys, "robustness", "cartpole", "--plan", str(saved), "--trials", "2", "--duration",
                         "0.5", "--workers", "1", "--out", str(out), "--json")
    assert code in (0, 1)
    assert json.loads(text)["by_motion"].keys() == {"circle"}
    assert {json.loads(line)["motion"] for line in out.read_text().splitlines()} == {"circle"}


# 3. A verdict that means what it says ------------------------------------------------------------

def test_a_limit_cycle_is_balanced_but_not_tracking_and_exits_1(capsys):
    code, text, _ = _run(capsys, "simulate", "wheeled_pendulum", "line", "--mismatch", "0.5", "--duration", "60",
                         "--json")
    data = json.loads(text)
    assert code == 1 and data["balanced"] is True and data["tracked"] is False
    assert data["verdict"] == "balanced but not tracking" and data["tolerance_m"] == 0.02
    assert data["tail_max_error_m"] > 0.1 and np.degrees(data["tail_lean_amplitude_rad"]) > 10
    assert data["tail_output_amplitude_m"] > 0.1
    assert re.match(r"balanced but not tracking: the largest error over the last 20 % is 0\.1\d m, more than the "
                    r"0\.02 m tolerance; there the lean swings ±1\d\.\d deg and the output ±0\.1\d m", data["message"])
    # a tolerance that admits it: tracked, exit 0 (one verdict, the user's threshold)
    code, text, _ = _run(capsys, "simulate", "wheeled_pendulum", "line", "--mismatch", "0.5", "--duration", "60",
                         "--tolerance", "0.5", "--json")
    assert code == 0 and json.loads(text)["verdict"] == "tracked"


def test_the_robustness_verdict_is_simulate_s():
    from shapeplan.loop.robustness import Study, run_trial

    study = Study("cartpole", trials=1, motions=("line",), duration=2.0, push_max=0.0, mismatch=0.0, noise=0.0)
    record = run_trial(study, 0)
    assert record["success"] == (record["verdict"] == "tracked")
    strict = run_trial(Study("cartpole", trials=1, motions=("line",), duration=2.0, push_max=0.0, mismatch=0.0,
                             noise=0.0, tolerance=1e-9), 0)
    assert record["tail_max_error_m"] == strict["tail_max_error_m"]
    assert strict["verdict"] == ("tracked" if strict["tail_max_error_m"] <= 1e-9 else "balanced but not tracking")


@pytest.mark.parametrize("argv, option, words", [
    (["--duration", "0.001"], "--duration", "is shorter than one control period"),
    (["--control-period", "1e-6"], "--control-period", "lengthen the control period"),
    (["--duration", "1e5"], "--duration", "shorten the duration"),
])
def test_the_option_given_wrongly_is_the_one_named(capsys, argv, option, words):
    code, _, err = _run(capsys, "simulate", "cartpole", "line", *argv)
    assert code == 2 and f"error: {option}: " in err and words in err


def test_torque_limit_options_are_exclusive(capsys):
    code, _, err = _run(capsys, "simulate", "cartpole", "line", "--torque-limit", "1", "--no-torque-limits")
    assert code == 2 and "not allowed with argument --torque-limit" in err


@pytest.mark.parametrize("argv, option", [
    (["plan", "cartpole", "line", "--dt", "5", "--json"], "--dt"),
    (["simulate", "cartpole", "line", "--torque-limit", "1", "--no-torque-limits", "--json"], "--no-torque-limits"),
    (["plan", "cartpole", "line", "--bogus", "--json"], None),
    (["check", "no_such_robot", "--json"], None),
])
def test_bad_input_with_json_prints_one_json_object(capsys, argv, option):
    code, out, err = _run(capsys, *argv)
    assert code == 2
    error = json.loads(out)["error"]
    assert error["message"] and error["message"] in err
    assert error.get("option") == option


def test_a_bad_urdf_with_json_names_the_file(tmp_path, capsys):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'/>")
    code, out, _ = _run(capsys, "check", str(bad), "--json")
    assert code == 2 and json.loads(out)["error"]["file"] == str(bad)


def test_every_output_creates_its_folder(tmp_path):
    system = shapeplan.load("cartpole")
    p = shapeplan.plan(system, paper_motion("line", duration=2.0), dt=0.05)
    assert p.save(tmp_path / "a" / "b" / "plan.npz").is_file()
    from shapeplan.view.visualize import write_html

    assert Path(write_html(system, p, tmp_path / "c" / "play.html")).is_file()


# 4. What files say that is dropped silently ------------------------------------------------------

def test_joint_damping_and_friction_are_said_to_be_ignored(tmp_path):
    path = variant_file(tmp_path, TWO_WHEELER, ('<axis xyz="0 1 0"/>', '<axis xyz="0 1 0"/><dynamics damping="0.1" '
                                                                       'friction="0.02"/>'))
    [said] = [w for w in shapeplan.load(path).model_info.warnings if "<dynamics" in w]
    assert said.startswith("joint(s) 'left_wheel_joint': <dynamics damping friction> ignored: neither the planner "
                           "nor the simulator models joint damping or friction")


def test_a_drive_plugin_s_wheel_torque_is_the_effort_limit_of_wheels_without_one(tmp_path):
    text = TWO_WHEELER.read_text().replace('<limit effort="10" velocity="50"/>', "")
    path = tmp_path / "plugin.urdf"
    path.write_text(text.replace("<wheel_diameter>0.16</wheel_diameter>",
                                 "<wheel_diameter>0.16</wheel_diameter><max_wheel_torque>7.5</max_wheel_torque>"))
    system = shapeplan.load(path)
    assert system.coordinates.actuators == ("left_wheel_joint+right_wheel_joint",)
    np.testing.assert_allclose(system.effort_limits, [15.0])  # a unit input is the total torque of both wheels
    assert sum("says <max_wheel_torque>7.5</max_wheel_torque>: taken as its effort limit" in w
               for w in system.model_info.warnings) == 2
    bare = tmp_path / "bare.urdf"
    bare.write_text(text)
    unrated = shapeplan.load(bare)  # no plugin torque, no effort: the plugin still drives the wheels, unrated
    assert unrated.m == 1 and np.isinf(unrated.effort_limits).all()
    assert sum("drives it and gives no torque: taken as a motor without a rating" in w
               for w in unrated.model_info.warnings) == 2
    unnamed = tmp_path / "unnamed.urdf"
    unnamed.write_text(text.replace("<left_joint>left_wheel_joint</left_joint>", "").replace(
        "<right_joint>right_wheel_joint</right_joint>", ""))
    assert shapeplan.load(unnamed).m == 0  # wheels no plugin names and no effort: no motor


def test_a_cart_on_two_axles_is_told_what_it_is(tmp_path, capsys):
    text = TWO_WHEELER.read_text()
    i = text.index("  <gazebo>")
    rear = text[text.index('  <joint name="left_wheel_joint"'):i].replace("left_wheel", "rear_left_wheel").replace(
        "right_wheel", "rear_right_wheel").replace('xyz="0 0.18 -0.1"', 'xyz="-0.4 0.18 -0.1"').replace(
        'xyz="0 -0.18 -0.1"', 'xyz="-0.4 -0.18 -0.1"')
    path = tmp_path / "cart4.urdf"
    path.write_text(text[:i] + rear + text[i:])
    for sidecar in (None, '[ground]\nkind = "wheel"\n'):
        if sidecar:
            path.with_name("cart4.shapeplan.toml").write_text(sidecar)
        code, _, err = _run(capsys, "check", str(path))
        assert code == 2 and "on two axles 0.4 m apart: a vehicle on two axles stands by itself and does not " \
                             "balance" in err
        assert "prismatic joint along its heading" in err and "[ground]" not in err


# 5. Small things a user sees ---------------------------------------------------------------------

def test_check_says_each_warning_once_and_fits_the_terminal(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "100")
    code, out, err = _run(capsys, "check", str(FIXTURES / "rounded" / "wheeled_pendulum_cad.urdf"))
    assert code == 0 and (out + err).count("multiple of pi/2") == 1 and "warnings: 4, on stderr" in out
    assert max(map(len, out.splitlines())) <= 100
    over = variant_file(tmp_path, FIXTURES / "published" / "cartpole_drake.urdf", (
        "</robot>", '<transmission name="t"><joint name="theta"/><actuator name="a"/></transmission></robot>'))
    code, out, _ = _run(capsys, "check", str(over))
    assert code == 1 and max(map(len, out.splitlines())) <= 100
    assert "--actuated x" in out.replace("\n", " ")


def test_related_numbers_share_one_noise_floor():
    from shapeplan.formatting import quantities

    assert quantities([9e-13, 2.38e-12], "m") == ["9e-13 m", "2.38e-12 m"]
    assert quantities([1e-14, 2e-13], "m") == ["0 m", "0 m"]


def test_the_initial_state_warning_has_no_noise_for_a_lean():
    with pytest.warns(shapeplan.planning.planner.InitialStateWarning, match=r"lean 0 deg\)"):
        shapeplan.plan(shapeplan.load("cartpole"), paper_motion("circle"))


def test_a_run_shorter_than_a_lap_is_not_judged_on_a_last_lap():
    from shapeplan.loop.simulation import simulate

    system = shapeplan.load("cartpole")
    circle = shapeplan.plan(system, paper_motion("circle"))
    short = simulate(system, circle, duration=5.0)
    assert short.tail_window == "last 20 %" and "last lap" not in short.message
    assert simulate(system, circle, duration=circle.duration).tail_window == "last lap"


def test_the_hyperbolic_reason_points_only_at_what_fails():
    report = shapeplan.check(shapeplan.load("cartpole", actuated=["cart_x", "pole"]))
    reason = report["hyperbolic"].reason
    assert "(ii)" in reason and "(vii)" not in reason and "(ix)" not in reason


def test_a_zero_radius_wheel_names_its_link(tmp_path, capsys):
    collision = '<collision>\n      <origin xyz="0 0 0" rpy="1.5708 0 0"/>\n      <geometry><cylinder radius="0.08"'
    path = variant_file(tmp_path, TWO_WHEELER, (collision, collision.replace('radius="0.08"', 'radius="0"')))
    code, _, err = _run(capsys, "check", str(path))
    assert code == 2 and "link 'left_wheel': its collision cylinder has radius 0" in err


def test_long_lists_end_and_installed_files_are_told_to_use_spec(capsys):
    code, _, err = _run(capsys, "check", "erd:talos_reduced")
    assert code == 2
    assert re.search(r"arm_right_1_link and \d+ more\)", err)
    assert "given with --spec FILE" in err and "site-packages/cmeel.prefix" not in err.split("add [ground]")[1]


def test_the_rollout_figure_labels_its_error_curve():
    pytest.importorskip("matplotlib")
    from shapeplan.view.plots import plot_rollout
    from shapeplan.loop.simulation import simulate

    system = shapeplan.load("cartpole")
    rollout = simulate(system, shapeplan.plan(system, paper_motion("line", duration=2.0), dt=0.05), duration=1.0)
    fig = plot_rollout(rollout, system)
    labels = [t.get_text() for t in fig.axes[2].get_legend().get_texts()]
    assert "|y - y_d|" in labels
    assert "tracked" in fig._suptitle.get_text()
