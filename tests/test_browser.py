"""The playback HTML in a real browser: headless Chromium renders it with WebGL, offline.

Skipped unless Debian's Chromium is at /usr/bin/chromium and Playwright is installed (CI
installs both). Also writes docs/figures/playback.png, the README's picture of the ballbot's
join-circle-leave plan.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from browser_utils import browser_missing, check_page

_MISSING = browser_missing()
pytestmark = pytest.mark.skipif(_MISSING is not None, reason=f"browser test skipped: {_MISSING}")

import shapeplan  # noqa: E402  (after the skip: nothing to do without a browser)
from shapeplan.planning.planner import plan  # noqa: E402
from shapeplan.loop.simulation import simulate  # noqa: E402
from shapeplan.planning.trajectories import paper_motion  # noqa: E402
from shapeplan.view.visualize import write_html  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
FIGURE = REPO / "docs" / "figures" / "playback.png"
VIEWPORT = (1280, 720)
SCREENSHOT_AT = 30.0  # [s] into the motion: on the circle


def geometry_nodes(system) -> list[str]:
    """``<link>_<k>`` for the k-th ``<visual>`` of each link."""
    robot = ET.fromstring(system.path.read_text())
    return [f"/meshcat/{system.name}/visuals/{link.get('name')}_{k}"
            for link in robot.iter("link") for k, _ in enumerate(link.findall("visual"))]


def assert_clean(report: dict) -> None:
    assert report["page_errors"] == [], report["page_errors"]
    assert report["console_errors"] == [], report["console_errors"]
    assert report["external_requests"] == [], f"the page reached out: {report['external_requests']}"
    assert report["requests"], "the page itself was requested"


def assert_rendered(report: dict, viewport=VIEWPORT) -> None:
    canvas = report["canvas"]
    assert (canvas["width"], canvas["height"]) == viewport
    assert canvas["distinct_colors"] > 100, "the WebGL canvas is blank or flat"
    assert canvas["content_fraction"] > 0.002, "hiding the robot and paths changes (almost) no pixel"


def assert_plays(report: dict, duration: float, actions: int) -> None:
    animation = report["animation"]
    assert animation is not None and animation["playing"]
    assert animation["actions"] == actions
    assert animation["duration"] == pytest.approx(duration, abs=1 / 30 + 1e-6)
    t0, t1 = animation["times"]
    assert 0.5 * animation["gap_s"] < t1 - t0 < 3 * animation["gap_s"]  # real time (loosely: a busy machine)
    assert animation["moved"], "no animated object moved between two reads"


@pytest.fixture(scope="module")
def ballbot():
    return shapeplan.load("ballbot")


@pytest.fixture(scope="module")
def join_circle_leave(ballbot):
    return plan(ballbot, paper_motion("join-circle-leave"), "exact", motion="join-circle-leave")


def test_ballbot_plan_plays_offline_and_makes_the_readme_figure(ballbot, join_circle_leave, tmp_path):
    from PIL import Image

    page = write_html(ballbot, join_circle_leave, tmp_path / "ballbot.html")
    FIGURE.parent.mkdir(parents=True, exist_ok=True)
    report = check_page(page.as_uri(), screenshot=FIGURE, seek=SCREENSHOT_AT - join_circle_leave.t[0],
                        viewport=VIEWPORT)
    assert_clean(report)
    assert_rendered(report)
    assert set(geometry_nodes(ballbot)) <= set(report["meshes"])
    assert {"/meshcat/paths/desired", "/meshcat/paths/planned"} <= set(report["lines"])
    assert_plays(report, join_circle_leave.t[-1] - join_circle_leave.t[0], actions=len(geometry_nodes(ballbot)))
    image = np.asarray(Image.open(FIGURE).convert("RGB"))
    assert image.shape == (VIEWPORT[1], VIEWPORT[0], 3)
    assert np.unique(image.reshape(-1, 3), axis=0).shape[0] > 100  # a picture, not a blank page


def test_cartpole_rollout_plays_offline(tmp_path):
    cartpole = shapeplan.load("cartpole")
    planned = plan(cartpole, paper_motion("line"), "exact", dt=0.02, motion="line")
    rollout = simulate(cartpole, planned, start="planned", duration=14.0)  # mid-way: t = 1 s, moving
    page = write_html(cartpole, rollout, tmp_path / "cartpole.html")
    report = check_page(page.as_uri(), viewport=(800, 600))
    assert_clean(report)
    assert_rendered(report, viewport=(800, 600))
    assert set(geometry_nodes(cartpole)) <= set(report["meshes"])
    assert {"/meshcat/paths/desired", "/meshcat/paths/simulated"} <= set(report["lines"])
    assert_plays(report, rollout.t[-1] - rollout.t[0], actions=2)


def test_a_robot_drawn_from_meshes_plays_offline(tmp_path):
    from test_visualize import write_published_cartpole

    urdf = write_published_cartpole(tmp_path)
    system = shapeplan.load(urdf)
    planned = plan(system, paper_motion("line"), "exact", dt=0.05, motion="line")
    page = write_html(system, planned, tmp_path / "meshes.html", package_dirs={"mypkg": tmp_path / "src" / "mypkg"})
    report = check_page(page.as_uri(), viewport=(800, 600))
    assert_clean(report)  # the meshes travel inside the page: nothing is fetched
    assert_rendered(report, viewport=(800, 600))
    assert {f"/meshcat/cartpole/visuals/{n}" for n in ("cart_0", "pole_0", "pole_1")} <= set(report["meshes"])
    assert_plays(report, planned.t[-1] - planned.t[0], actions=3)
