"""The CLI's contract under bad numbers: exit 0, 1 or 2 with a message, never 3, always within seconds.

``shapeplan.cli.main`` runs in-process with seeded random bad values (nan, ±inf, negative,
zero, huge, tiny, garbage) for every numeric option of ``plan`` and ``simulate``, on the
cart-pole and a short line so that a value that happens to be valid still runs quickly.
"""

from __future__ import annotations

import os
import time

import numpy as np
import pytest

from shapeplan.cli import main

#: The bad values drawn from: non-finite, signs, magnitudes, garbage.
BAD = ("nan", "inf", "-inf", "-1", "0", "-0", "1e300", "-1e300", "1e-300", "abc", "", "1,2", "0x10", "--")
#: Values per option (seeded).
DRAWS = 4
#: Longest a call may take [s]. Measured: 0.002 s when refused before loading, up to 2.4 s for a
#: value that is valid and simulates the 0.5 s run (planning and controller design included).
MAX_CALL_S = 8.0

SHORT = ["--param", "duration=2", "--dt", "0.05"]
PLAN = ["plan", "cartpole", "line", *SHORT]
SIM = ["simulate", "cartpole", "line", *SHORT, "--duration", "0.5"]

#: (name, argv builder): every numeric option of plan and simulate, including inside --param and --push.
OPTIONS = {
    "plan --dt": lambda v: ["plan", "cartpole", "line", "--param", "duration=2", "--dt", v],
    "plan --param duration": lambda v: ["plan", "cartpole", "line", "--dt", "0.05", "--param", f"duration={v}"],
    "plan --param goal": lambda v: [*PLAN, "--param", f"goal={v},1"],
    "plan --param start": lambda v: [*PLAN, "--param", f"start=0,{v}"],
    "plan --param radius": lambda v: ["plan", "cartpole", "circle", "--dt", "0.05", "--param", f"radius={v}"],
    "plan --param omega": lambda v: ["plan", "cartpole", "circle", "--dt", "0.05", "--param", f"omega={v}"],
    "plan --points": lambda v: ["plan", "cartpole", "waypoints", "--dt", "0.05", "--points", f"0,0;1,{v}"],
    "plan --param max_speed": lambda v: ["plan", "cartpole", "waypoints", "--dt", "0.05", "--param",
                                         f"max_speed={v}"],
    "simulate --dt": lambda v: ["simulate", "cartpole", "line", "--param", "duration=2", "--duration", "0.5",
                                "--dt", v],
    "simulate --duration": lambda v: ["simulate", "cartpole", "line", *SHORT, "--duration", v],
    "simulate --control-period": lambda v: [*SIM, "--control-period", v],
    "simulate --mismatch": lambda v: [*SIM, "--mismatch", v],
    "simulate --noise": lambda v: [*SIM, "--noise", v],
    "simulate --torque-limit": lambda v: [*SIM, "--torque-limit", v],
    "simulate --seed": lambda v: [*SIM, "--seed", v],
    "simulate --push time": lambda v: [*SIM, "--push", f"{v},0.1"],
    "simulate --push impulse": lambda v: [*SIM, "--push", f"-5.8,{v}"],
    "simulate --push text": lambda v: [*SIM, "--push", v],
    "simulate --rolling-friction": lambda v: [*SIM, "--engine", "mujoco", "--rolling-friction", v],
    "plan --table-dt": lambda v: [*PLAN, "--table", os.devnull, "--force", "--table-dt", v],
    "simulate --param duration": lambda v: ["simulate", "cartpole", "line", "--dt", "0.05", "--duration", "0.5",
                                            "--param", f"duration={v}"],
}


def _draws(name: str) -> list[str]:
    rng = np.random.default_rng(sum(map(ord, name)))  # seeded per option: the same draws on every run
    return [str(v) for v in rng.choice(BAD, size=DRAWS, replace=False)]


CASES = [(name, value) for name in OPTIONS for value in _draws(name)]


def _call(argv, capsys) -> tuple[int, str, str, float]:
    start = time.perf_counter()
    code = main(argv)
    elapsed = time.perf_counter() - start
    out, err = capsys.readouterr()
    return code, out, err, elapsed


@pytest.mark.parametrize("name, value", CASES, ids=[f"{n}={v!r}" for n, v in CASES])
def test_bad_value_exits_0_1_or_2_quickly(name, value, capsys):
    argv = OPTIONS[name](value)
    code, out, err, elapsed = _call(argv, capsys)
    assert code in (0, 1, 2), (argv, code, err)
    assert "internal error" not in err and "Traceback" not in err, (argv, err)
    assert elapsed < MAX_CALL_S, (argv, elapsed)
    if code == 2:
        assert err.startswith("shapeplan: error:") or "usage:" in err, (argv, err)
    elif code == 1:
        assert out.strip() or err.strip(), argv  # a failure says why


@pytest.mark.parametrize("argv, flag, words", [
    (["plan", "ballbot", "line", "--dt", "5"], "--dt", ["too coarse", "1.25 s"]),
    (["plan", "ballbot", "line", "--dt", "0"], "--dt", ["positive"]),
    (["plan", "ballbot", "line", "--dt", "-0.01"], "--dt", ["positive"]),
    (["plan", "ballbot", "line", "--dt", "1e-5"], "--dt", ["1,000,000 samples", "100,000", "s of planning"]),
    (["simulate", "cartpole", "line", "--duration", "-5"], "--duration", ["positive"]),
    (["simulate", "cartpole", "line", "--duration", "1e9"], "--duration", ["500,000,000,000 steps", "300,000"]),
    (["simulate", "cartpole", "line", "--control-period", "0"], "--control-period", ["positive"]),
    (["simulate", "cartpole", "line", "--seed", "-3"], "--seed", ["non-negative integer"]),
    (["simulate", "cartpole", "line", "--push", "1,1,1"], "--push", ["2 impulse component(s)", "1 axis (x)"]),
])
def test_the_issue_s_examples_name_the_option(argv, flag, words, capsys):
    code, _, err, elapsed = _call(argv, capsys)
    assert code == 2, err
    assert err.startswith(f"shapeplan: error: {flag}: "), err
    for word in words:
        assert word in err, (word, err)
    # refused up front: before loading (measured 2 ms) or, for the push, before planning (0.2 s)
    assert elapsed < 1.0


def test_push_outside_the_simulated_window_is_refused(capsys):
    code, _, err, _ = _call([*SIM, "--push", "100,0.1"], capsys)
    assert code == 2
    # the cart-pole's exact plan starts 6.003 s before the motion: the window is [-6.003, -5.503] s
    assert "--push: push 0 at t = 100 s lies outside the simulated window [-6.003, -5.503] s" in err


def test_version_and_usage_errors_return_their_codes(capsys):
    import shapeplan

    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"shapeplan {shapeplan.__version__}"
    assert main(["plan", "cartpole"]) == 2  # missing MOTION: argparse's usage error
    assert "usage:" in capsys.readouterr().err
    assert main(["simulate", "cartpole", "line", "--seed", "1.5"]) == 2
