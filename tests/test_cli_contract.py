"""What the CLI promises: JSON that says what happened, units, the output axis, erd:NAME, the process.

The CLI runs in-process (``shapeplan.cli.main``) except for the two tests at the end, which
need a real process: the console entry point and a reader that closes the pipe early.
"""

from __future__ import annotations

import json
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import shapeplan
from shapeplan.cli import _q, main
from shapeplan.planning.planner import InitialStateWarning
from shapeplan.model.robots import erd_robots
from shapeplan.loop.simulation import Push
from shapeplan.planning.trajectories import paper_motion

REPO = Path(__file__).resolve().parents[1]
CARTPOLE = (REPO / "robots/cartpole/cartpole.urdf").read_text()


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def cartpole_y(tmp_path_factory) -> Path:
    """The bundled cart-pole turned to slide along y (its pole then leans about x)."""
    text = CARTPOLE.replace('<robot name="cartpole">', '<robot name="cartpole_y">', 1)
    text = text.replace('<axis xyz="1 0 0"/>', '<axis xyz="0 1 0"/>', 1)  # the rail
    hinge = text.index('<joint name="pole"')
    text = text[:hinge] + text[hinge:].replace('<axis xyz="0 1 0"/>', '<axis xyz="1 0 0"/>', 1)
    path = tmp_path_factory.mktemp("cartpole_y") / "cartpole_y.urdf"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def tilted(tmp_path_factory) -> Path:
    """A cart-pole on a rail tilted 17 deg: gravity acts on the cart, property (iii) fails."""
    path = tmp_path_factory.mktemp("tilted") / "tilted.urdf"
    path.write_text(CARTPOLE.replace('<axis xyz="1 0 0"/>', '<axis xyz="1 0 0.3"/>', 1))
    return path


# --------------------------------------------------------------------------- the JSON says what happened


def test_plan_json_says_how_the_planner_ended(capsys):
    code, out, _ = run(capsys, "plan", "cartpole", "line", "--dt", "0.05", "--json")
    data = json.loads(out)
    assert code == 0
    assert data["method"] == "exact" and data["duration_s"] == 10.0
    assert data["message"].startswith("stable inversion converged (last update")
    assert data["torque_units"] == ["N"]  # the cart-pole's input is a force on a prismatic joint


@pytest.mark.parametrize("command, key", [("plan", "success"), ("simulate", "balanced")])
def test_a_refused_robot_still_prints_one_json_object(capsys, tilted, command, key):
    code, out, err = run(capsys, command, str(tilted), "line", "--json")
    assert code == 1
    data = json.loads(out)  # exactly one object: json.loads refuses trailing data
    assert data[key] is False and data["refused"] is True and data["property"] == "iii"
    assert "property (iii)" in data["message"] and "gravity acts on the external variable 'cart_x'" in data["message"]


def test_simulate_json_final_and_tail_errors(capsys):
    code, out, _ = run(capsys, "simulate", "cartpole", "line", "--dt", "0.05", "--param", "duration=2",
                       "--duration", "2", "--start", "rest", "--json")
    data = json.loads(out)
    assert code == 0 and data["balanced"] is True
    assert data["fell_at_s"] is None and data["tracked"] is True and data["verdict"] == "tracked"
    assert data["message"].startswith("tracked: balanced throughout, largest error over the last 20 % ")
    assert data["method"] == "exact" and data["duration_s"] == 2.0
    # the rollout starts at the plan's first sample, 6.003 s before the motion (pre-actuation)
    t0, t1 = data["tail_window_s"]
    assert data["tail_window"] == "last 20 %"
    assert t1 - t0 == pytest.approx(0.2 * 2.0, abs=2e-3)
    assert data["tail_max_error_m"] >= data["final_error_m"] > 0.0
    assert 0.0 < data["sim_wall_s"] < 30.0


def test_rollout_final_error_is_the_last_sample_and_tail_is_the_window():
    s = shapeplan.load("cartpole")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InitialStateWarning)
        p = shapeplan.plan(s, paper_motion("line", duration=2.0), dt=0.05)
    r = shapeplan.simulate(s, p, start="rest", duration=3.0)
    assert r.final_error_m == r.error[-1]
    window = (r.t >= r.tail_window_s[0]) & (r.t <= r.tail_window_s[1])
    assert r.tail_max_error_m == r.error[window].max()
    assert r.tail_window_s[1] == r.t[-1]
    assert r.tail_window_s[1] - r.tail_window_s[0] == pytest.approx(0.2 * (r.t[-1] - r.t[0]), abs=1.01 * (r.t[1] - r.t[0]))  # from the first sample in it
    assert r.sim_wall_s > 0.0 and r.duration_s == 3.0 and r.method == "exact"


@pytest.mark.parametrize("method", ["exact", "paper"])
def test_default_duration_of_a_periodic_motion_is_three_laps_for_both_planners(method):
    s = shapeplan.load("cartpole")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InitialStateWarning)
        p = shapeplan.plan(s, paper_motion("circle"), method, dt=0.05)
    assert p.periodic and p.t[0] == 0.0
    # a long control period keeps this fast: what is checked is the length chosen
    r = shapeplan.simulate(s, p, control_period=0.02)
    assert r.duration_s == pytest.approx(60.0)  # three 20 s laps, whichever planner
    assert r.lap == pytest.approx(20.0) and r.tail_window == "last lap"


# --------------------------------------------------------------------------- output axis, units, pushes


def test_a_planar_robot_along_y_tracks_the_y_component(cartpole_y):
    s = shapeplan.load(cartpole_y)
    assert s.output_axes == ("y",)
    p = shapeplan.plan(s, paper_motion("line", goal=(0.5, 2.0)), dt=0.05)
    # the line goes (0, 0) -> (0.5, 2): the y-cart ends at 2 m, not at x's 0.5 m
    assert p.y_desired[-1, 0] == pytest.approx(2.0, abs=1e-12)
    assert p.rmse_m < 1e-5
    assert p.extra["output_axes"] == ["y"]


def test_plots_say_y_and_mark_pushes(cartpole_y):
    pytest.importorskip("matplotlib")
    from shapeplan.view import plots

    s = shapeplan.load(cartpole_y)
    p = shapeplan.plan(s, paper_motion("line", goal=(0.5, 2.0), duration=2.0), dt=0.05)
    assert plots.plot_plan(p, s).axes[0].get_ylabel() == "y [m]"
    r = shapeplan.simulate(s, p, duration=1.0, pushes=[Push(-5.5, (0.05,))])
    fig = plots.plot_rollout(r, s)
    ax_xy, ax_shape, ax_err = fig.axes[:3]
    assert ax_xy.get_ylabel() == "y [m]"
    for ax in (ax_xy, ax_shape, ax_err):  # one vertical line at the push time on every time axis
        verticals = [ln for ln in ax.get_lines() if np.ptp(ln.get_xdata()) == 0 and ln.get_xdata()[0] == -5.5]
        assert len(verticals) == 1, ax.get_title()
    plots._pyplot().close(fig)


def test_summary_units_and_noise_floor(capsys):
    code, out, _ = run(capsys, "plan", "ballbot", "line", "--dt", "0.05")
    assert code == 0
    assert "peak torque" in out and " N·m, plan time" in out  # the ballbot's motors are torques
    code, out, _ = run(capsys, "plan", "cartpole", "line", "--dt", "0.05")
    assert " N, plan time" in out  # the cart-pole's is a force
    assert _q(3e-17, "m") == "0 m" and _q(-2e-13) == "0" and _q(1.234e-5, "m") == "1.23e-05 m"


def test_push_with_two_components_on_a_planar_robot_is_refused():
    s = shapeplan.load("cartpole")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InitialStateWarning)
        p = shapeplan.plan(s, paper_motion("line", duration=2.0), dt=0.05)
    with pytest.raises(shapeplan.InputError, match=r"2 impulse component\(s\) but the robot's output moves along "
                                                   r"1 axis \(x\)") as info:
        shapeplan.simulate(s, p, duration=1.0, pushes=[Push(-5.5, (0.1, 0.1))])
    assert info.value.option == "pushes"


# --------------------------------------------------------------------------- example-robot-data by name


def test_robots_erd_lists_names_and_paths(capsys):
    code, out, _ = run(capsys, "robots", "--erd")
    assert code == 0
    rows = [line.split() for line in out.splitlines()]
    assert len(rows) == len(erd_robots()) >= 60  # 69 URDFs in example-robot-data 6.0.0
    names = {name: Path(path) for name, path in rows}
    assert names["solo12"].name == "solo12.urdf" and names["solo12"].is_file()
    # a stem shipped twice is named with its folder
    assert "anymal" not in names and "anymal_c_simple_description/anymal" in names


def test_check_erd_name_gives_a_verdict(capsys):
    code, out, err = run(capsys, "check", "erd:double_pendulum", "--json")
    assert code in (0, 1, 2), err
    assert "internal error" not in err
    assert "double_pendulum.urdf" in (out + err)


def test_unknown_erd_name_lists_close_matches(capsys):
    code, _, err = run(capsys, "check", "erd:solo13")
    assert code == 2
    assert "example-robot-data has no robot 'solo13'; closest: solo12, solo" in err
    assert "shapeplan robots --erd" in err
    code, _, err = run(capsys, "check", "erd:anymal")  # two folders ship an anymal.urdf
    assert code == 2
    assert ("ships 'anymal' 2 times; name one: anymal_b_simple_description/anymal, "
            "anymal_c_simple_description/anymal") in err


# --------------------------------------------------------------------------- a real process


def test_entry_point_version():
    result = subprocess.run([sys.executable, "-m", "shapeplan", "--version"], capture_output=True, text=True,
                            cwd=REPO, timeout=120)
    assert result.returncode == 0 and result.stdout.strip() == f"shapeplan {shapeplan.__version__}"


def test_a_closed_pipe_ends_quietly():
    # `shapeplan check ballbot | head -0`: the reader is gone before the table is written
    result = subprocess.run(f"'{sys.executable}' -m shapeplan check ballbot | head -0; exit ${{PIPESTATUS[0]}}",
                            shell=True, executable="/bin/bash", capture_output=True, text=True, cwd=REPO, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""
