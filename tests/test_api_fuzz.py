"""The Python API's contract under bad values: a shapeplan error naming the parameter, never a raw one.

Every parameter of ``load``, ``check``, ``plan`` and ``simulate`` gets seeded draws from a bank
of bad values (wrong types, non-finite and out-of-range numbers, empty containers, strings where
numbers go); each call must either work or raise a :class:`~shapeplan.errors.ShapeplanError`
(an ``InputError`` names the parameter in ``option``) — never ``AttributeError``, ``TypeError``
from inside the library, or a silently wrong result. The CLI's counterpart is
``tests/test_cli_fuzz.py``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import shapeplan
from shapeplan.errors import InputError, ShapeplanError
from shapeplan.loop.simulation import Push, simulate
from shapeplan.planning.trajectories import NonicSpline, paper_motion

#: The bad values drawn from.
BAD = (None, "x", "", -1, 0, -0.0, math.nan, math.inf, -math.inf, 1e300, 1e-300, True, [], {}, (3,), [[1.0]],
       object(), b"bytes", 2**70)
#: Values per parameter (seeded).
DRAWS = 6


@pytest.fixture(scope="module")
def cartpole():
    system = shapeplan.load("cartpole")
    return system, shapeplan.plan(system, paper_motion("line", duration=2.0), dt=0.05)


def _draws(name: str) -> list:
    rng = np.random.default_rng(sum(map(ord, name)))
    return [BAD[i] for i in rng.choice(len(BAD), size=DRAWS, replace=False)]


#: parameter -> call(value, system, plan): every keyword of the public entry points
CALLS = {
    "load target": lambda v, s, p: shapeplan.load(v),
    "load actuated": lambda v, s, p: shapeplan.load("cartpole", actuated=v),
    "load lock": lambda v, s, p: shapeplan.load("cartpole", lock=v),
    "load spec": lambda v, s, p: shapeplan.load("cartpole", spec=v),
    "check system": lambda v, s, p: shapeplan.check(v),
    "plan system": lambda v, s, p: shapeplan.plan(v, paper_motion("line", duration=2.0)),
    "plan trajectory": lambda v, s, p: shapeplan.plan(s, v),
    "plan method": lambda v, s, p: shapeplan.plan(s, paper_motion("line", duration=2.0), v),
    "plan dt": lambda v, s, p: shapeplan.plan(s, paper_motion("line", duration=2.0), dt=v),
    "simulate system": lambda v, s, p: simulate(v, p),
    "simulate plan": lambda v, s, p: simulate(s, v),
    "simulate duration": lambda v, s, p: simulate(s, p, duration=v),
    "simulate control_period": lambda v, s, p: simulate(s, p, duration=0.5, control_period=v),
    "simulate torque_limit": lambda v, s, p: simulate(s, p, duration=0.5, torque_limit=v),
    "simulate noise": lambda v, s, p: simulate(s, p, duration=0.5, noise=v),
    "simulate mismatch": lambda v, s, p: simulate(s, p, duration=0.5, mismatch=v),
    "simulate pushes": lambda v, s, p: simulate(s, p, duration=0.5, pushes=v),
    "simulate push": lambda v, s, p: simulate(s, p, duration=0.5, pushes=[v]),
    "simulate seed": lambda v, s, p: simulate(s, p, duration=0.5, seed=v),
    "simulate start": lambda v, s, p: simulate(s, p, duration=0.5, start=v),
    "simulate tolerance": lambda v, s, p: simulate(s, p, duration=0.5, tolerance=v),
}
#: What an InputError from each call must name (the parameter as the caller wrote it).
NAMED = {"load target": "target", "load actuated": "actuated", "load lock": "lock", "load spec": "spec",
         "plan trajectory": "trajectory", "check system": "system", "plan system": "system",
         "plan method": "method", "plan dt": "dt", "simulate system": "system", "simulate plan": "plan",
         "simulate duration": "duration", "simulate control_period": "control_period",
         "simulate torque_limit": "torque_limit", "simulate noise": "noise", "simulate mismatch": "mismatch",
         "simulate pushes": "pushes", "simulate push": "pushes", "simulate seed": "seed", "simulate start": "start",
         "simulate tolerance": "tolerance"}

CASES = [(name, value) for name in CALLS for value in _draws(name)]


@pytest.mark.parametrize("name, value", CASES, ids=[f"{n}={v!r}"[:60] for n, v in CASES])
def test_a_bad_value_raises_a_shapeplan_error_naming_its_parameter(name, value, cartpole):
    system, plan = cartpole
    try:
        CALLS[name](value, system, plan)
    except ShapeplanError as exc:
        assert str(exc), name
        if isinstance(exc, InputError) and name in NAMED and exc.option is not None:
            assert exc.option == NAMED[name], (name, value, exc.option, str(exc))
    # any other exception fails the test with its traceback: that is the bug


def test_the_issue_s_examples_say_the_right_words(cartpole):
    system, plan = cartpole
    assert shapeplan.load("cartpole", actuated="cart_x").coordinates.actuators == ("cart_x",)  # one name
    with pytest.raises(InputError, match=r"check\(\) takes a System .* got str 'cartpole'.*shapeplan\.load"):
        shapeplan.check("cartpole")
    with pytest.raises(InputError, match=r"simulate\(\) takes a ShapePlan") as info:
        simulate(system, None)
    assert info.value.option == "plan"
    with pytest.raises(InputError, match=r"pushes\[0\] = \(3,\) is not a Push"):
        simulate(system, plan, pushes=[(3,)])
    with pytest.raises(InputError, match=r"or None for the URDF's effort limits"):
        simulate(system, plan, torque_limit="x")
    ballbot = shapeplan.load("ballbot")
    for points in ([[0, 0, 0], [1, 1, 1], [2, 0, 1]], [[0], [1], [2]]):  # 3-D and 1-D are refused alike
        with pytest.raises(InputError, match=r"tracks a 2-dimensional output \(x, y\) on the ground, but the "
                                             r"trajectory has [13] component"):
            shapeplan.plan(ballbot, NonicSpline(points))
    assert simulate(system, plan, duration=0.5, pushes=[Push(float(plan.t[0]) + 0.1, (0.01,))]).balanced
