"""CAD-rounded URDFs: the rounding and offsets of an export are read as what they mean.

SolidWorks' URDF exporter, and many hand-written files, write ``rpy="1.5708 0 0"``, ``3.1416``
and ``-1.5708`` for pi/2 and pi (3.7e-6 and 7.3e-6 rad off) and put a wheel's or a ball's COM a
fraction of a millimetre off its axle or centre. Read literally, such residues make the inertia
change with the ground position (a wheel turned off its spin axis, two axles microradians apart,
gravity turning the wheel), so the ground coordinate becomes a shape variable and the robot
leaves the class the planner works on. The loader reads an angle within 2e-3 rad of a nonzero
multiple of pi/2 as that multiple, and takes a COM within 5% of the radius onto the axle (centre).

Each published twin in ``tests/fixtures/published/`` has a twin in ``tests/fixtures/rounded/``
written the way such an export writes it: joint origins, inertials and collisions in frames
turned by rounded angles (the axes and inertias given in the turned frames), and, on the wheel
and ball robots, the wheel or ball COM 0.05 mm off its axle or centre. Read as the loader reads
it, each is the same robot as its exact twin: the same external/shape split, K⁰ and
zero-dynamics rates, and the same plan; the loader says what it corrected. Beside it, the
refusal: a wheel COM 10 mm off its axle (well over 5% of the 0.08 m radius) is a real unbalanced
wheel, kept as written, and the robot is then outside the class.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import shapeplan
from shapeplan.cli import main
from shapeplan.model.output_form import linearize
from shapeplan.planning.planner import plan
from shapeplan.planning.trajectories import paper_motion

FIXTURES = Path(__file__).resolve().parent / "fixtures"
PUBLISHED = FIXTURES / "published"
ROUNDED = FIXTURES / "rounded"

#: name, exact twin, rounded twin, load options, the COM warnings the rounded twin gives
PAIRS = [
    ("ballbot", PUBLISHED / "ballbot_pybullet.urdf", ROUNDED / "ballbot_cad.urdf", {"actuated": ["ball_joint"]},
     ("ball 'ball': its COM, 0.05 mm off its centre (a CAD export's offset), is taken on the centre",)),
    ("wheeled_pendulum", PUBLISHED / "wheeled_pendulum_gazebo.urdf", ROUNDED / "wheeled_pendulum_cad.urdf", {},
     ("wheel 'left_wheel': its COM, 0.05 mm off its axle (a CAD export's offset), is taken on the axle",
      "wheel 'right_wheel': its COM, 0.05 mm off its axle (a CAD export's offset), is taken on the axle")),
    ("cartpole", PUBLISHED / "cartpole_drake.urdf", ROUNDED / "cartpole_cad.urdf", {}, ()),
    ("cartpole3d", PUBLISHED / "cartpole3d_pybullet.urdf", ROUNDED / "cartpole3d_cad.urdf", {}, ()),
]
IDS = [p[0] for p in PAIRS]

#: The angles an exporter writes for -pi/2, pi/2 and pi (4 decimals).
ROUNDED_ANGLES = {"1.5708", "-1.5708", "3.1416"}
#: K⁰ and the zero-dynamics rates: relative to the exact twin's largest entry.
LINEAR_RTOL = 1e-4
#: The inertia matrix and gravity at seeded states: relative to the exact twin's largest entry.
DYNAMICS_RTOL = 1e-9
#: Planned outputs of the two twins agree within this [m]; the rounded twin tracks within it.
PLAN_TOL_M = 1e-6


@pytest.fixture(scope="module", params=PAIRS, ids=IDS)
def pair(request):
    name, exact, rounded, options, com_warnings = request.param
    return shapeplan.load(exact, **options), shapeplan.load(rounded, **options), rounded, com_warnings


def _rpy_numbers(path: Path) -> list[str]:
    """Every number of every ``rpy`` attribute of the file, as written (the leading comment left out)."""
    xml = re.sub(r"<!--.*?-->", "", path.read_text(), flags=re.S)
    return [v for text in re.findall(r'rpy="([^"]*)"', xml) for v in text.split()]


def _within(exact, rounded, rtol: float, what: str) -> None:
    exact, rounded = np.asarray(exact, dtype=float), np.asarray(rounded, dtype=float)
    assert exact.shape == rounded.shape, (what, exact.shape, rounded.shape)
    scale = float(np.abs(exact).max(initial=0.0))
    assert np.abs(exact - rounded).max(initial=0.0) <= rtol * scale, (what, np.abs(exact - rounded).max())


@pytest.mark.parametrize("name, exact, rounded, options, com_warnings", PAIRS, ids=IDS)
def test_rounded_twin_is_written_as_an_export_writes_it(name, exact, rounded, options, com_warnings):
    # every angle is an exporter's rounded quarter turn or 0, at least three of them
    numbers = _rpy_numbers(rounded)
    turned = [v for v in numbers if float(v) != 0.0]
    assert set(turned) <= ROUNDED_ANGLES, set(turned) - ROUNDED_ANGLES
    assert len(turned) >= 3, turned
    assert rounded.read_text().lstrip().startswith('<?xml version="1.0"?>\n<!--')
    assert exact.name in rounded.read_text().split("-->")[0]  # the comment names the exact twin


def test_rounded_twin_has_the_exact_split(pair):
    exact, rounded, _, _ = pair
    a, b = exact.coordinates, rounded.coordinates
    assert a.independent == b.independent
    assert len(a.independent) == len(b.independent)
    assert a.external == b.external and a.shape == b.shape
    assert [a.independent[i] for i in a.external] == [b.independent[i] for i in b.external]
    assert [a.independent[i] for i in a.shape] == [b.independent[i] for i in b.shape]
    assert len(a.actuators) == len(b.actuators) == exact.m == rounded.m
    assert (exact.n, exact.n_x, exact.n_s) == (rounded.n, rounded.n_x, rounded.n_s)
    assert exact.output_axes == rounded.output_axes


def test_rounded_twin_has_the_exact_dynamics(pair):
    exact, rounded, _, _ = pair
    rng = np.random.default_rng(11)
    q = rng.uniform(-0.4, 0.4, size=(6, exact.n))
    _within(exact.mass_matrix(q), rounded.mass_matrix(q), DYNAMICS_RTOL, "M")
    _within(exact.gravity(q), rounded.gravity(q), DYNAMICS_RTOL, "G")
    _within(exact.F, rounded.F, DYNAMICS_RTOL, "F")


def test_rounded_twin_has_the_exact_K0_and_zero_dynamics_rates(pair):
    exact, rounded, _, _ = pair
    la, lb = linearize(exact), linearize(rounded)
    _within(la.K0, lb.K0, LINEAR_RTOL, "K0")
    _within(la.rates, lb.rates, LINEAR_RTOL, "rates")
    assert np.all(lb.rates > 0)


def test_rounded_twin_plans_like_the_exact(pair):
    exact, rounded, _, _ = pair
    line = paper_motion("line", duration=3.0)
    pa, pb = plan(exact, line), plan(rounded, line)
    assert pa.success and pb.success, (pa.message, pb.message)
    ya, yb = np.asarray(pa.y_planned), np.asarray(pb.y_planned)
    assert ya.shape == yb.shape, (ya.shape, yb.shape)
    assert np.abs(ya - yb).max() <= PLAN_TOL_M, np.abs(ya - yb).max()
    assert pb.rmse_m <= PLAN_TOL_M


def test_rounded_twin_says_what_was_corrected(pair):
    _, rounded, path, com_warnings = pair
    warnings = rounded.model_info.warnings
    count = sum(1 for v in _rpy_numbers(path) if float(v) != 0.0)
    said = [w for w in warnings if w.startswith(f"{count} angle(s) within 0.002 rad of a multiple of pi/2")]
    assert len(said) == 1, warnings
    assert "read as exact" in said[0]
    for line in com_warnings:
        assert any(w.startswith(line) for w in warnings), (line, warnings)
    assert not any("kept as written" in w for w in warnings), warnings


# --------------------------------------------------------------------------------------
# The refusal: a wheel COM well off its axle is a real unbalanced wheel
# --------------------------------------------------------------------------------------

LEFT_COM = '<origin xyz="0.00005 0 0" rpy="0 0 1.5708"/>'


def test_wheel_com_far_off_the_axle_is_kept(tmp_path, capsys):
    source = ROUNDED / "wheeled_pendulum_cad.urdf"
    text = source.read_text()
    assert text.count(LEFT_COM) == 1
    path = tmp_path / "wheeled_pendulum_unbalanced.urdf"
    path.write_text(text.replace(LEFT_COM, LEFT_COM.replace('xyz="0.00005 0 0"', 'xyz="0.01 0 0"')))
    system = shapeplan.load(path)
    kept = "wheel 'left_wheel': its COM is 10 mm off its axle, so gravity turns it as it rolls (kept as written)"
    assert kept in system.model_info.warnings
    assert any(w.startswith("wheel 'right_wheel': its COM, 0.05 mm off its axle") for w in system.model_info.warnings)
    c = system.coordinates
    assert "ground_x" in [c.independent[i] for i in c.shape]  # gravity turns the wheel, so the ground position
    assert main(["check", str(path)]) == 1
    out, err = capsys.readouterr()
    assert f"warning: {kept}" in err
    assert "all properties hold" not in out
