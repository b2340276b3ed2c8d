"""The plan as a table: what the controller follows, at the control period, with each joint's effort."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import numpy as np
import pytest

import shapeplan

_CACHE: dict = {}


def planned(name, motion):
    if (name, motion) not in _CACHE:
        s = shapeplan.load(name)
        _CACHE[name, motion] = s, shapeplan.plan(s, shapeplan.paper_motion(motion), dt=0.01)
    return _CACHE[name, motion]


def test_the_table_is_the_plan_the_controller_follows():
    s, p = planned("ballbot", "circle")
    table = p.table(0.002, s)
    t = table["t [s]"]
    assert t[0] == p.t[0] and np.allclose(np.diff(t), 0.002) and t[-1] <= p.t[-1] + 1e-12
    ref = p.sample(t)
    np.testing.assert_array_equal(table["y_x [m]"], ref["y"][:, 0])
    np.testing.assert_array_equal(table["dy_y [m/s]"], ref["dy"][:, 1])
    np.testing.assert_array_equal(table["tau_motor_x [N m]"], ref["tau"][:, 0])
    # at the plan's own grid (every fifth row) the values are the plan's samples
    np.testing.assert_allclose(table["lean_y [rad]"][::5], p.q_s[: t[::5].size, 0], rtol=0, atol=1e-15)
    # the efforts: the ball's and the body's joints, equal and opposite
    np.testing.assert_allclose(table["effort_ball_ry [N m]"], -table["effort_lean_y [N m]"], atol=1e-12)


def test_without_a_system_the_columns_are_numbered():
    _, p = planned("cartpole", "line")
    table = p.table(0.01)
    assert list(table)[:4] == ["t [s]", "y_x [m]", "dy_x [m/s]", "shape_0 [rad]"]
    assert not any(name.startswith("effort_") for name in table)


def test_the_cli_writes_a_csv_a_spreadsheet_opens(tmp_path):
    out = tmp_path / "plan.csv"
    result = subprocess.run([sys.executable, "-m", "shapeplan", "plan", "wheeled_pendulum", "line", "--json",
                             "--table", str(out)], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["success"]
    with out.open(newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], np.array(rows[1:], float)
    assert header[0] == "t [s]" and "effort_wheel [N m]" in header and "effort_lean [N m]" in header
    assert np.allclose(np.diff(body[:, 0]), 0.002)
    assert body.shape[1] == len(header) and np.all(np.isfinite(body))


def test_the_cli_refuses_a_bad_period_and_keeps_an_existing_file(tmp_path):
    out = tmp_path / "plan.csv"
    out.write_text("mine")
    bad = subprocess.run([sys.executable, "-m", "shapeplan", "plan", "cartpole", "line", "--table", str(out),
                          "--table-dt", "0", "--force"], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "--table-dt" in bad.stderr
    kept = subprocess.run([sys.executable, "-m", "shapeplan", "plan", "cartpole", "line", "--table", str(out)],
                          capture_output=True, text=True, timeout=120)
    assert kept.returncode == 2 and out.read_text() == "mine"
