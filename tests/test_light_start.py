"""A light start: ``import shapeplan`` and the checker load no heavy dependency they do not use."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from shapeplan.model.structure import _bounded_least_squares

#: Modules that cost a large part of a second to import and that neither the import nor the check uses.
HEAVY = ("scipy.optimize", "scipy.interpolate", "scipy.linalg", "matplotlib", "meshcat", "yourdfpy", "trimesh")


def imported_after(code: str) -> dict:
    """Run ``code`` in a fresh interpreter; which HEAVY modules it imported, and the public names' owners."""
    probe = (f"import sys, json\n{code}\n"
             f"heavy = [m for m in {HEAVY!r} if m in sys.modules]\n"
             "import shapeplan\n"
             "owners = {n: getattr(getattr(shapeplan, n), '__module__', None) for n in shapeplan.__all__}\n"
             "print(json.dumps({'heavy': heavy, 'owners': owners}))\n")
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60, check=True)
    return json.loads(result.stdout)


def test_import_shapeplan_loads_no_heavy_dependency():
    found = imported_after("import shapeplan")
    assert found["heavy"] == []
    # and every public name is still there, from the module that defines it
    owners = found["owners"]
    assert owners["plan"] == "shapeplan.planning.planner"
    assert owners["load"] == "shapeplan"
    assert owners["check"] == "shapeplan.properties.check"
    assert owners["paper_motion"] == "shapeplan.planning.trajectories.motions"
    assert owners["simulate"] == "shapeplan.loop.simulation"
    assert owners["System"] == "shapeplan.model.system"
    assert owners["ShapeplanError"] == "shapeplan.errors"


def test_the_check_path_loads_no_scipy():
    found = imported_after("import shapeplan\nassert shapeplan.check(shapeplan.load('ballbot')).holds")
    assert found["heavy"] == []


def test_unknown_attribute_is_an_attribute_error():
    import shapeplan

    with pytest.raises(AttributeError, match="no attribute 'plane'"):
        shapeplan.plane  # noqa: B018
    assert {"plan", "load", "check"} <= set(dir(shapeplan))


def _circle_and_line(z):
    return np.array([z[0] ** 2 + z[1] ** 2 - 4.0, z[0] - z[1]])


def _circle_and_line_jacobian(z):
    return np.array([[2 * z[0], 2 * z[1]], [1.0, -1.0]])


def test_bounded_least_squares_finds_the_zero_in_the_box():
    # x^2 + y^2 = 4 and x = y: the box [0, 3]^2 holds (sqrt 2, sqrt 2) only
    z, f = _bounded_least_squares(_circle_and_line, _circle_and_line_jacobian, np.array([2.5, 0.5]),
                                  np.zeros(2), np.full(2, 3.0))
    np.testing.assert_allclose(z, [np.sqrt(2.0), np.sqrt(2.0)], rtol=0, atol=1e-13)
    assert np.abs(f).max() < 1e-13


def test_bounded_least_squares_stops_at_the_box_when_the_zero_is_outside():
    # z - 5 = 0 has its zero outside [0, 1]: the best point of the box is its edge, residual -4
    z, f = _bounded_least_squares(lambda z: z - 5.0, lambda z: np.eye(1), np.array([0.2]), np.zeros(1), np.ones(1))
    assert z[0] == pytest.approx(1.0, abs=1e-15)
    assert f[0] == pytest.approx(-4.0, abs=1e-15)


def test_the_planner_imports_neither_scipy_interpolate_nor_optimize():
    # 0.65 s and 0.3 s of a plan command's start: only the motions and methods that use them pay them
    heavy = set(imported_after("import shapeplan.planning.planner, shapeplan.planning.trajectories")["heavy"])
    assert not heavy & {"scipy.interpolate", "scipy.optimize"}, heavy
