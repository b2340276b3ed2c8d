"""shapeplan.view.plots: figures of a real (small) plan, and matplotlib stays lazy.

The plan is the cart-pole line at dt = 0.02 s (exact, with pre- and post-actuation), plus
the same line with the paper's free maps, whose internal output differs from the physical
one, so both branches of every plot are drawn.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matplotlib")

import shapeplan
from shapeplan.planning.planner import plan
from shapeplan.planning.trajectories import paper_motion

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def mpl():
    import matplotlib

    matplotlib.use("Agg")  # headless, set here only: the library never picks a backend
    import matplotlib.pyplot as plt

    yield matplotlib
    plt.close("all")


@pytest.fixture(scope="module")
def cartpole():
    return shapeplan.load("cartpole")


@pytest.fixture(scope="module")
def exact_plan(cartpole):
    return plan(cartpole, paper_motion("line"), "exact", dt=0.02, motion="line")


@pytest.fixture(scope="module")
def free_plan(cartpole):
    return plan(cartpole, paper_motion("line"), "paper", dt=0.02, maps="free", motion="line")


def labelled(ax) -> bool:
    return bool(ax.get_xlabel()) and bool(ax.get_ylabel()) and ax.get_legend() is not None


def units(ax) -> tuple[str, str]:
    """The bracketed units of the x and y labels."""
    return tuple(label[label.index("[") :] for label in (ax.get_xlabel(), ax.get_ylabel()))


def shaded_spans(ax) -> list:
    """The axvspan rectangles marking time outside [0, duration]."""
    return list(ax.patches)


def test_fixture_plans_have_the_branches_the_tests_need(exact_plan, free_plan):
    assert exact_plan.t[0] < 0.0 and exact_plan.t[-1] > exact_plan.duration  # pre-/post-actuation
    assert free_plan.t[0] == 0.0 and free_plan.t[-1] == free_plan.duration
    assert not np.array_equal(free_plan.y_internal, free_plan.y_planned)
    assert np.array_equal(exact_plan.y_internal, exact_plan.y_planned)


def test_plot_xy_planar_is_x_against_time(mpl, exact_plan):
    from matplotlib.figure import Figure

    from shapeplan.view.plots import plot_xy

    fig = plot_xy(exact_plan)
    assert isinstance(fig, Figure)
    (ax,) = fig.axes
    assert labelled(ax)
    assert units(ax) == ("[s]", "[m]")
    assert [line.get_label() for line in ax.lines] == ["desired", "planned"]
    assert ax.lines[0].get_linestyle() == "--" and ax.lines[1].get_linestyle() == "-"
    np.testing.assert_array_equal(ax.lines[1].get_xdata(), exact_plan.t)
    assert len(shaded_spans(ax)) == 2  # before 0 and after the end


def test_plot_xy_draws_internal_output_when_it_differs(mpl, free_plan):
    from shapeplan.view.plots import plot_xy

    (ax,) = plot_xy(free_plan).axes
    assert len(ax.lines) == 3
    assert "internal" in ax.lines[2].get_label()
    assert shaded_spans(ax) == []  # the paper plan lives on [0, duration] only


def test_plot_xy_into_given_axes_of_ballbot_shaped_plan(mpl, exact_plan):
    """A two-dimensional output is drawn as a path: y against x, equal axes."""
    import dataclasses

    import matplotlib.pyplot as plt

    from shapeplan.view.plots import plot_xy

    # An XY version of the cart-pole plan (y = x / 2): exercises the path branch without a ballbot plan.
    lift = lambda y: np.hstack([y, 0.5 * y])  # noqa: E731
    xy = dataclasses.replace(exact_plan, y_desired=lift(exact_plan.y_desired),
                             y_planned=lift(exact_plan.y_planned), y_internal=lift(exact_plan.y_internal))
    fig, ax = plt.subplots()
    assert plot_xy(xy, ax=ax) is fig
    assert units(ax) == ("[m]", "[m]")
    assert len(ax.lines) == 2
    np.testing.assert_allclose(ax.lines[1].get_ydata(), 0.5 * ax.lines[1].get_xdata())
    assert len(ax.collections) == 2  # planned position marked at t = 0 and t = duration


def test_plot_shape_in_degrees_with_joint_names(mpl, exact_plan, cartpole):
    from shapeplan.view.plots import plot_shape

    (ax,) = plot_shape(exact_plan, cartpole).axes
    assert labelled(ax)
    assert units(ax) == ("[s]", "[deg]")
    assert [line.get_label() for line in ax.lines] == list(cartpole.coordinates.shape_names)
    np.testing.assert_allclose(ax.lines[0].get_ydata(), np.degrees(exact_plan.q_s[:, 0]))
    (ax,) = plot_shape(exact_plan).axes
    assert [line.get_label() for line in ax.lines] == ["q_s[0]"]


def test_plot_error_physical_and_internal(mpl, exact_plan, free_plan):
    from shapeplan.view.plots import plot_error

    (ax,) = plot_error(exact_plan).axes
    assert labelled(ax)
    assert units(ax) == ("[s]", "[m]")
    assert len(ax.lines) == 1 and ax.get_yscale() == "log"
    (ax,) = plot_error(free_plan).axes
    assert len(ax.lines) == 2
    np.testing.assert_allclose(ax.lines[1].get_ydata(),
                               np.linalg.norm(free_plan.y_internal - free_plan.y_desired, axis=1))


def test_plot_plan_has_three_labelled_panels_and_saves_png(mpl, exact_plan, cartpole, tmp_path):
    from shapeplan.view.plots import plot_plan, save_figure

    fig = plot_plan(exact_plan, cartpole)
    assert len(fig.axes) == 3
    assert all(labelled(ax) for ax in fig.axes)
    assert [len(ax.lines) for ax in fig.axes] == [2, 1, 1]
    path = save_figure(fig, tmp_path / "sub" / "plan.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plot_rejects_what_is_not_a_plan(mpl):
    from shapeplan.view.plots import plot_xy

    with pytest.raises(TypeError, match="ShapePlan"):
        plot_xy({"t": [0.0]})


def test_plot_shape_rejects_a_system_of_another_size(mpl, exact_plan):
    from shapeplan.view.plots import plot_shape

    with pytest.raises(ValueError, match="shape joint"):
        plot_shape(exact_plan, shapeplan.load("ballbot"))


def test_importing_plots_does_not_import_matplotlib():
    code = "import sys, shapeplan.view.plots; sys.exit(any(m.split('.')[0] == 'matplotlib' for m in sys.modules))"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])}
    result = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr or "matplotlib was imported by `import shapeplan.view.plots`"


def test_missing_matplotlib_names_the_extra(exact_plan, tmp_path):
    """With matplotlib unimportable, a plot call fails with the install hint."""
    path = exact_plan.save(tmp_path / "plan.npz")
    code = (
        "import sys; sys.modules['matplotlib'] = None; sys.modules['matplotlib.pyplot'] = None\n"
        "from shapeplan.view.plots import plot_xy\n"
        "from shapeplan.planning.shape_plan import ShapePlan\n"
        f"p = ShapePlan.load({str(path)!r})\n"
        "try:\n    plot_xy(p)\nexcept ImportError as e:\n    print(e)\n"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])}
    result = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert "pip install 'shapeplan[plot]'" in result.stdout, result.stdout + result.stderr


def test_plot_rollout_has_labelled_output_shape_and_error_panels(mpl, cartpole, exact_plan):
    from shapeplan.view.plots import plot_rollout

    r = shapeplan.simulate(cartpole, exact_plan, duration=3.0)
    fig = plot_rollout(r, cartpole)
    ax_out, ax_shape, ax_err = fig.axes[:3]
    assert labelled(ax_out) and labelled(ax_err)
    assert units(ax_out) == ("[s]", "[m]")  # planar: x against time
    assert units(ax_err) == ("[s]", "[m]")
    assert ax_shape.get_ylabel() == "lean [deg]" and ax_shape.get_legend() is not None
    assert [line.get_label() for line in ax_shape.get_lines()] == ["pole"]
    np.testing.assert_allclose(ax_shape.get_lines()[0].get_ydata(), np.degrees(r.q[:, -1]))
    assert {line.get_label() for line in ax_out.get_lines()} >= {"desired", "actual"}
