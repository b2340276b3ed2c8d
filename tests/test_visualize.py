"""shapeplan.view.visualize: the playback HTML holds the robot, its paths and a real-time animation
that follows the record; the viewer's server never outlives the call; the CLI options.

No browser here (tests/test_browser.py renders the page). The HTML is read back by decoding
meshcat's own commands (msgpack, base64 in ``data:`` URLs), and the animation is checked
against answers independent of the module: the ballbot's ball centre is the planned output at
the ball's radius above the floor, the cart-pole's rod hangs 0.5 m from a hinge on the cart.
"""

from __future__ import annotations

import base64
import dataclasses
import inspect
import json
import math
import os
import re
import selectors
import signal
import subprocess
import sys
import time
import urllib.request
import warnings
import xml.etree.ElementTree as ET
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

import shapeplan
from shapeplan.view import visualize
from shapeplan.cli import main
from shapeplan.planning.planner import plan
from shapeplan.planning.shape_plan import ShapePlan
from shapeplan.loop.simulation import simulate
from shapeplan.planning.trajectories import paper_motion
from shapeplan.view.visualize import DESIRED_Z, TRACE_Z, MeshWarning, playback_html, serve, write_html

umsgpack = pytest.importorskip("umsgpack")  # meshcat's own msgpack, installed with it

REPO = Path(__file__).resolve().parents[1]
FPS = 30
BALL_RADIUS = 0.1058  # [m], robots/ballbot/ballbot.urdf
CART_HALF_HEIGHT, HINGE_ABOVE_CART, POLE_HALF_LENGTH = 0.05, 0.05, 0.5  # [m], robots/cartpole/cartpole.urdf


# --------------------------------------------------------------------------- helpers
def commands(html: str) -> list[dict]:
    """meshcat's drawing commands embedded in a static page, decoded."""
    blobs = re.findall(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"\)', html)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


def by_type(cmds, kind):
    return [c for c in cmds if c["type"] == kind]


def the_animation(cmds) -> dict:
    """path -> {"fps", "position": (F, 3), "quaternion": (F, 4) as x, y, z, w, "frames": (F,)}."""
    (anim,) = by_type(cmds, "set_animation")
    out = {}
    for item in anim["animations"]:
        clip = item["clip"]
        tracks = {t["name"]: t for t in clip["tracks"]}
        out[item["path"]] = {
            "fps": clip["fps"],
            "frames": np.array([k["time"] for k in tracks[".position"]["keys"]]),
            "position": np.array([k["value"] for k in tracks[".position"]["keys"]]),
            "quaternion": np.array([k["value"] for k in tracks[".quaternion"]["keys"]]),
        }
    return out


def line_points(cmds, path) -> np.ndarray:
    """(K, 3) points of the Line object set at ``path``."""
    (cmd,) = [c for c in by_type(cmds, "set_object") if c["path"] == path]
    obj = cmd["object"]
    assert obj["object"]["type"] == "Line"
    (geometry,) = obj["geometries"]
    packed = geometry["data"]["attributes"]["position"]
    raw = packed["array"]
    data = np.frombuffer(raw.data if hasattr(raw, "data") else raw, dtype=np.float32)
    return data.reshape(-1, packed["itemSize"])


def geometry_nodes(system) -> list[str]:
    """The node path of each ``<visual>``: ``<link>_<k>`` for the k-th visual of a link (Pinocchio's names)."""
    robot = ET.fromstring(system.path.read_text())
    return [f"/meshcat/{system.name}/visuals/{link.get('name')}_{k}"
            for link in robot.iter("link") for k, _ in enumerate(link.findall("visual"))]


def rotation(quaternion_xyzw: np.ndarray) -> np.ndarray:
    """(F, 4) unit quaternions (x, y, z, w) -> (F, 3, 3) rotation matrices."""
    x, y, z, w = np.moveaxis(quaternion_xyzw, -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def descendants(pid: int) -> dict[int, str]:
    """Living descendants of ``pid`` -> their command line (psutil if installed, else /proc)."""
    try:
        import psutil
    except ImportError:
        psutil = None
    if psutil is not None:
        out = {}
        for child in psutil.Process(pid).children(recursive=True):
            try:
                if child.status() != psutil.STATUS_ZOMBIE:
                    out[child.pid] = " ".join(child.cmdline())
            except psutil.NoSuchProcess:
                continue
        return out
    if not os.path.isdir("/proc"):
        pytest.skip("needs psutil or /proc to list child processes")
    parents = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = Path(f"/proc/{entry}/stat").read_text()
            except OSError:
                continue
            fields = stat[stat.rindex(")") + 2 :].split()
            if fields[0] != "Z":
                parents[int(entry)] = int(fields[1])
    out, todo = {}, [pid]
    while todo:
        parent = todo.pop()
        for child, ppid in parents.items():
            if ppid == parent and child not in out:
                cmdline = Path(f"/proc/{child}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
                out[child] = cmdline
                todo.append(child)
    return out


def alive(pid: int) -> bool:
    """Whether ``pid`` is a living (not zombie) process."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat[stat.rindex(")") + 2] != "Z"


def meshcat_servers(pid: int) -> set[int]:
    return {p for p, cmd in descendants(pid).items() if "meshcat" in cmd or "zmq" in cmd}


def read_until(proc: subprocess.Popen, pattern: str, timeout: float) -> tuple[str, re.Match]:
    """Read ``proc.stderr`` until a line matches ``pattern``; returns everything read and the match."""
    seen, sel = "", selectors.DefaultSelector()
    sel.register(proc.stderr, selectors.EVENT_READ)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if not sel.select(timeout=max(0.0, deadline - time.monotonic())):
            break
        line = proc.stderr.readline()
        if not line:
            break
        seen += line
        match = re.search(pattern, line)
        if match:
            return seen, match
    proc.kill()
    raise AssertionError(f"no line matching {pattern!r} within {timeout} s; stderr so far:\n{seen}")


# --------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def ballbot():
    return shapeplan.load("ballbot")


@pytest.fixture(scope="module")
def cartpole():
    return shapeplan.load("cartpole")


@pytest.fixture(scope="module")
def ballbot_plan(ballbot):
    return plan(ballbot, paper_motion("line"), "exact", dt=0.02, motion="line")


@pytest.fixture(scope="module")
def cartpole_rollout(cartpole):
    planned = plan(cartpole, paper_motion("line"), "exact", dt=0.02, motion="line")
    return simulate(cartpole, planned, start="rest", duration=2.0)


@pytest.fixture(scope="module")
def ballbot_html(ballbot, ballbot_plan):
    return playback_html(ballbot, ballbot_plan)


@pytest.fixture(scope="module")
def cartpole_html(cartpole, cartpole_rollout):
    return playback_html(cartpole, cartpole_rollout)


# --------------------------------------------------------------------------- the page
class _Links(HTMLParser):
    def __init__(self):
        super().__init__()
        self.urls, self.scripts, self._in_script, self._script = [], [], False, []

    def handle_starttag(self, tag, attrs):
        for name, value in attrs:
            if name in ("src", "href") and value is not None:
                self.urls.append((tag, value))
        if tag == "script":
            self._in_script, self._script = True, []

    def handle_data(self, data):
        if self._in_script:
            self._script.append(data)

    def handle_endtag(self, tag):
        if tag == "script":
            self._in_script = False
            self.scripts.append("".join(self._script))


@pytest.mark.parametrize("page", ["ballbot_html", "cartpole_html"])
def test_the_page_is_self_contained(page, request):
    html = request.getfixturevalue(page)
    assert html.lstrip().startswith("<!DOCTYPE html>")
    links = _Links()
    links.feed(html)
    assert links.urls == [], f"the page links to {links.urls}"
    assert "MeshCat" in links.scripts[0] and len(links.scripts[0]) > 500_000  # the viewer, inlined (no src above)
    fetched = re.findall(r'fetch\("([^"]{0,40})', html)
    assert fetched and all(u.startswith("data:") for u in fetched), "commands arrive as data: URLs only"


@pytest.mark.parametrize("page, system, trace", [("ballbot_html", "ballbot", "planned"),
                                                 ("cartpole_html", "cartpole", "simulated")])
def test_the_page_holds_every_geometry_the_paths_and_one_animation(page, system, trace, request):
    cmds = commands(request.getfixturevalue(page))
    system = request.getfixturevalue(system)
    nodes = geometry_nodes(system)
    objects = {c["path"] for c in by_type(cmds, "set_object")}
    assert set(nodes) <= objects
    assert {"/meshcat/paths/desired", f"/meshcat/paths/{trace}"} <= objects
    assert sorted(the_animation(cmds)) == sorted(nodes)  # every geometry is animated
    (anim,) = by_type(cmds, "set_animation")
    assert anim["options"]["play"] is True and anim["options"]["repetitions"] == math.inf  # plays and loops


def test_the_animation_is_real_time_over_the_whole_plan(ballbot_html, ballbot_plan):
    for track in the_animation(commands(ballbot_html)).values():
        assert track["fps"] == FPS
        frames = track["frames"]
        np.testing.assert_array_equal(frames, np.arange(frames.size))  # one key per frame
        span = frames[-1] / FPS  # [s] of playback
        assert ballbot_plan.t[-1] - ballbot_plan.t[0] - 1 / FPS < span <= ballbot_plan.t[-1] - ballbot_plan.t[0]


def test_the_ball_follows_the_planned_output(ballbot_html, ballbot_plan):
    ball = the_animation(commands(ballbot_html))["/meshcat/ballbot/visuals/ball_0"]
    t = ballbot_plan.t[0] + ball["frames"] / FPS
    expected_xy = np.column_stack([np.interp(t, ballbot_plan.t, ballbot_plan.y_planned[:, k]) for k in range(2)])
    # y_planned comes from the dynamics, the frames from the plan's state: equal to its 1e-6 m accuracy
    np.testing.assert_allclose(ball["position"][:, :2], expected_xy, atol=2e-5)
    np.testing.assert_allclose(ball["position"][:, 2], BALL_RADIUS, atol=1e-12)
    assert np.ptp(ball["position"][:, 0]) > 1.9  # the 2 m line, played
    np.testing.assert_allclose(np.linalg.norm(ball["quaternion"], axis=1), 1.0, atol=1e-9)


def test_the_pole_hangs_from_the_cart_hinge(cartpole_html, cartpole_rollout):
    anim = the_animation(commands(cartpole_html))
    cart, pole = anim["/meshcat/cartpole/visuals/cart_0"], anim["/meshcat/cartpole/visuals/pole_0"]
    t = cartpole_rollout.t[0] + cart["frames"] / FPS
    np.testing.assert_allclose(cart["position"][:, 0], np.interp(t, cartpole_rollout.t, cartpole_rollout.y[:, 0]),
                               atol=1e-9)
    np.testing.assert_allclose(cart["position"][:, 1:], [[0.0, CART_HALF_HEIGHT]] * t.size, atol=1e-12)
    # the rod's axis is the rotated z axis; its centre is half a length along it from the hinge
    axis = rotation(pole["quaternion"])[:, :, 2]
    hinge = cart["position"] + [0.0, 0.0, HINGE_ABOVE_CART]
    np.testing.assert_allclose(pole["position"], hinge + POLE_HALF_LENGTH * axis, atol=1e-9)
    np.testing.assert_allclose(axis[:, 1], 0.0, atol=1e-12)  # it swings in the x-z plane


def test_the_paths_lie_on_the_floor_under_the_output(cartpole_html, cartpole_rollout):
    cmds = commands(cartpole_html)
    desired, actual = line_points(cmds, "/meshcat/paths/desired"), line_points(cmds, "/meshcat/paths/simulated")
    np.testing.assert_allclose(desired, np.column_stack([cartpole_rollout.y_desired[:, 0], 0 * cartpole_rollout.t,
                                                         DESIRED_Z + 0 * cartpole_rollout.t]), atol=1e-6)
    np.testing.assert_allclose(actual[:, 0], cartpole_rollout.y[:, 0], atol=1e-6)
    np.testing.assert_allclose(actual[:, 2], TRACE_Z, atol=1e-7)


def test_a_long_path_is_thinned_keeping_both_ends(ballbot):
    fine = plan(ballbot, paper_motion("line"), "exact", dt=0.004, motion="line")
    assert fine.t.size > 4000
    cmds = commands(playback_html(ballbot, fine))
    for name, y in (("desired", fine.y_desired), ("planned", fine.y_planned)):
        points = line_points(cmds, f"/meshcat/paths/{name}")
        assert 2000 < points.shape[0] <= 4001
        np.testing.assert_allclose(points[[0, -1], :2], y[[0, -1]], atol=1e-6)


def test_the_camera_frames_the_whole_motion(ballbot_html):
    cmds = commands(ballbot_html)
    shifts = {c["path"]: np.array(c["matrix"]).reshape(4, 4).T for c in by_type(cmds, "set_transform")
              if c["path"] in ("/meshcat", "/Grid", "/Axes")}
    assert len(shifts) == 3 and all(np.allclose(m, shifts["/meshcat"]) for m in shifts.values())
    centre = -shifts["/meshcat"][:3, 3]  # what the camera orbits (meshcat's origin)
    (cam,) = [c for c in by_type(cmds, "set_property") if c["path"] == "/Cameras/default/rotated/<object>"]
    assert cam["property"] == "position"
    x, y, z = cam["value"]  # three.js, Y up
    eye = np.array([x, -z, y])  # relative to the centre, world Z up
    points = [line_points(cmds, "/meshcat/paths/desired").astype(float)]
    points += [track["position"] for track in the_animation(cmds).values()]
    rel = np.concatenate(points) - centre - eye
    forward = -eye / np.linalg.norm(eye)
    angle = np.degrees(np.arccos(rel @ forward / np.linalg.norm(rel, axis=1)))
    assert angle.max() < 75.0 / 2  # everything inside the vertical field of view ...
    assert angle.max() > 0.5 * 75.0 / 2  # ... and filling a good part of it
    assert 0 < eye[2] and np.degrees(np.arcsin(eye[2] / np.linalg.norm(eye))) < 60  # from above, not from the top


def test_a_rollout_that_fell_plays_up_to_its_last_finite_state(cartpole, cartpole_rollout):
    q = cartpole_rollout.q.copy()
    q[-10:] = np.nan
    fell = dataclasses.replace(cartpole_rollout, q=q, balanced=False)
    anim = the_animation(commands(playback_html(cartpole, fell)))
    frames = anim["/meshcat/cartpole/visuals/cart_0"]["frames"]
    assert frames[-1] / FPS <= cartpole_rollout.t[-11] - cartpole_rollout.t[0] < (frames[-1] + 1) / FPS
    assert all(np.isfinite(track["position"]).all() for track in anim.values())


def test_write_html_writes_the_page(tmp_path, ballbot, ballbot_plan):
    path = write_html(ballbot, ballbot_plan, tmp_path / "ballbot.html", fps=10)
    assert path == tmp_path / "ballbot.html"
    (track, *_) = the_animation(commands(path.read_text(encoding="utf-8"))).values()
    assert track["fps"] == 10


# --------------------------------------------------------------------------- published robots: meshes
CART_MM = (400.0, 200.0, 100.0)  # [mm]: the cart's box, written in millimetres as CAD exports do
POLE_SECTIONS, TIP_RADIUS_CM = 10, 3.0


def object_of(cmds, path) -> dict:
    """The three.js object sent to ``path`` (its geometry and material), decoded."""
    (cmd,) = [c for c in by_type(cmds, "set_object") if c["path"] == path]
    obj = cmd["object"]
    return {"object": obj["object"], "geometry": obj["geometries"][0], "material": obj["materials"][0]}


def buffer(packed, dtype) -> np.ndarray:
    raw = packed["array"]
    return np.frombuffer(raw.data if hasattr(raw, "data") else raw, dtype=dtype).reshape(-1, packed["itemSize"])


def mesh_arrays(cmds, path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) [m] and triangles (T, 3) of the triangle mesh sent to ``path``."""
    geometry = object_of(cmds, path)["geometry"]
    assert geometry["type"] == "BufferGeometry"
    data = geometry["data"]
    return buffer(data["attributes"]["position"], np.float32), buffer(data["index"], np.uint32)


def write_published_cartpole(root: Path, cart="package://mypkg/meshes/cart.stl", pole="meshes/pole.obj",
                             tip="meshes/tip.dae", pole_collision=True) -> Path:
    """The bundled cart-pole as a ROS package would ship it: meshes, not primitives.

    root/src/mypkg/meshes/cart.stl  the cart's box in mm (scale 0.001), through package://mypkg
    root/robot/cartpole.urdf        the URDF, outside the package
    root/robot/meshes/pole.obj      a 10-sided rod of half the length (scale 1 1 2), relative path
    root/robot/meshes/tip.dae       a ball at the pole's tip, in centimetres (<unit meter="0.01">)
    """
    import trimesh

    (root / "src" / "mypkg" / "meshes").mkdir(parents=True, exist_ok=True)
    (root / "robot" / "meshes").mkdir(parents=True, exist_ok=True)
    trimesh.creation.box(extents=CART_MM).export(root / "src" / "mypkg" / "meshes" / "cart.stl")
    trimesh.creation.cylinder(radius=0.01, height=0.5, sections=POLE_SECTIONS).export(root / "robot" / "meshes" / "pole.obj")
    dae = trimesh.creation.icosphere(subdivisions=1, radius=TIP_RADIUS_CM).export(file_type="dae")
    dae = dae.decode() if isinstance(dae, bytes) else dae
    (root / "robot" / "meshes" / "tip.dae").write_text(
        dae.replace("<up_axis>", '<unit meter="0.01" name="centimeter"/><up_axis>'))
    text = (REPO / "robots" / "cartpole" / "cartpole.urdf").read_text()
    text = text.replace('<geometry><box size="0.4 0.2 0.1"/></geometry>\n      <material',
                        f'<geometry><mesh filename="{cart}" scale="0.001 0.001 0.001"/></geometry>\n      <material', 1)
    text = text.replace('<geometry><cylinder radius="0.01" length="1.0"/></geometry>\n      <material name="pole_orange"/>\n    </visual>',
                        f'<geometry><mesh filename="{pole}" scale="1 1 2"/></geometry>\n      <material name="pole_orange"/>\n'
                        f'    </visual>\n    <visual>\n      <origin xyz="0 0 1.0"/>\n'
                        f'      <geometry><mesh filename="{tip}"/></geometry>\n    </visual>', 1)
    if not pole_collision:
        start = text.index("<collision>", text.index('<link name="pole">'))
        text = text[:start] + text[text.index("</collision>", start) + len("</collision>"):]
    urdf = root / "robot" / "cartpole.urdf"
    urdf.write_text(text)
    return urdf


@pytest.fixture(scope="module")
def published(tmp_path_factory):
    """(URDF path, its System, a short plan) of the published-style cart-pole."""
    urdf = write_published_cartpole(tmp_path_factory.mktemp("published"))
    system = shapeplan.load(urdf)
    return urdf, system, plan(system, paper_motion("line"), "exact", dt=0.05, motion="line")


def test_published_meshes_are_drawn_with_their_vertices_and_scale(published):
    urdf, system, p = published
    with warnings.catch_warnings():
        warnings.simplefilter("error", MeshWarning)  # every mesh is found: nothing falls back
        cmds = commands(playback_html(system, p, package_dirs={"mypkg": urdf.parents[1] / "src" / "mypkg"}))
    root = "/meshcat/cartpole/visuals"
    vertices, faces = mesh_arrays(cmds, f"{root}/cart_0")
    assert vertices.shape == (8, 3) and faces.shape == (12, 3)  # a box, its STL's 36 corners merged
    np.testing.assert_allclose(np.ptp(vertices, axis=0), np.array(CART_MM) * 1e-3, rtol=1e-6)
    vertices, faces = mesh_arrays(cmds, f"{root}/pole_0")
    assert vertices.shape == (2 * POLE_SECTIONS + 2, 3) and faces.shape == (4 * POLE_SECTIONS, 3)
    np.testing.assert_allclose(np.ptp(vertices, axis=0)[[0, 2]], [0.02, 1.0], rtol=1e-6)  # z scaled by 2
    vertices, faces = mesh_arrays(cmds, f"{root}/pole_1")
    assert vertices.shape == (42, 3) and faces.shape == (80, 3)  # icosphere, one subdivision
    np.testing.assert_allclose(np.linalg.norm(vertices, axis=1), TIP_RADIUS_CM * 0.01, rtol=1e-6)  # cm -> m
    assert object_of(cmds, f"{root}/cart_0")["material"]["color"] == 0x2659B2  # cart_blue: rgba 0.15 0.35 0.70 x 255, rounded
    # the meshes move as the primitives they replace: the cart's box centre is the cart
    anim = the_animation(cmds)
    cart, tip = anim[f"{root}/cart_0"], anim[f"{root}/pole_1"]
    t = p.t[0] + cart["frames"] / FPS
    np.testing.assert_allclose(cart["position"][:, 0], np.interp(t, p.t, p.y_planned[:, 0]), atol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(tip["position"] - cart["position"] - [0, 0, HINGE_ABOVE_CART], axis=1),
                               2 * POLE_HALF_LENGTH, atol=1e-9)  # the tip ball sits at the rod's end


@pytest.mark.parametrize("how", ["package_dirs", "--package-dir", "ROS_PACKAGE_PATH folder of packages",
                                 "ROS_PACKAGE_PATH package", "AMENT_PREFIX_PATH"])
def test_package_folders_come_from_the_caller_or_ros_package_path(how, published, tmp_path, monkeypatch, capsys):
    urdf, system, p = published
    src = urdf.parents[1] / "src"
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    if how == "AMENT_PREFIX_PATH":  # ROS 2: <prefix>/share/<package>, here a link to the sources
        (tmp_path / "install" / "share").mkdir(parents=True)
        (tmp_path / "install" / "share" / "mypkg").symlink_to(src / "mypkg")
        monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path / "install"))
    if how.startswith("ROS_PACKAGE_PATH"):
        monkeypatch.setenv("ROS_PACKAGE_PATH", os.pathsep.join([str(tmp_path / "elsewhere"),
                                                                 str(src if "folder" in how else src / "mypkg")]))
    page = tmp_path / "p.html"
    if how == "--package-dir":
        assert main(["plan", str(urdf), "line", "--dt", "0.05", "--html", str(page),
                     "--package-dir", f"mypkg={src / 'mypkg'}"]) == 0
        assert "warning" not in capsys.readouterr().err
        html = page.read_text(encoding="utf-8")
    else:
        with warnings.catch_warnings():
            warnings.simplefilter("error", MeshWarning)
            html = playback_html(system, p, package_dirs={"mypkg": src / "mypkg"} if how == "package_dirs" else None)
    vertices, _ = mesh_arrays(commands(html), "/meshcat/cartpole/visuals/cart_0")
    assert vertices.shape == (8, 3)


def test_an_unknown_package_falls_back_to_the_collision_box_with_a_warning(published, tmp_path, monkeypatch, capsys):
    urdf, system, p = published
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    with pytest.warns(MeshWarning) as caught:
        cmds = commands(playback_html(system, p))
    (message,) = [str(w.message) for w in caught]  # one line, for the one mesh not found
    assert message.startswith(f"{urdf}: link 'cart': visual mesh 'package://mypkg/meshes/cart.stl': not found")
    assert "pass --package-dir mypkg=DIR" in message and message.endswith("drawn as its collision box")
    cart = object_of(cmds, "/meshcat/cartpole/visuals/cart_0")["geometry"]
    assert cart["type"] == "BoxGeometry" and [cart[k] for k in ("width", "height", "depth")] == pytest.approx([0.4, 0.2, 0.1])
    mesh_arrays(cmds, "/meshcat/cartpole/visuals/pole_0")  # the pole's meshes are beside the URDF: drawn
    # the CLI prints the warning and still writes the page
    page = tmp_path / "p.html"
    assert main(["plan", str(urdf), "line", "--dt", "0.05", "--html", str(page)]) == 0
    err = capsys.readouterr().err
    assert f"shapeplan: warning: {urdf}: link 'cart': visual mesh 'package://mypkg/meshes/cart.stl'" in err
    assert page.is_file()


@pytest.fixture
def opened():
    """Every file opened while the test runs (an audit hook sees builtins.open, io.open and os.open)."""
    seen, state = [], {"on": True}

    def hook(event, args):
        if state["on"] and event == "open" and isinstance(args[0], (str, bytes, os.PathLike)):
            seen.append(os.path.realpath(os.fsdecode(args[0])))

    sys.addaudithook(hook)  # hooks cannot be removed: this one is switched off after the test
    yield seen
    state["on"] = False


@pytest.mark.parametrize("filename", ["../secret.stl", "../../../../../../../../../../etc/passwd", "/etc/passwd",
                                      "file:///etc/passwd", "package://mypkg/../../secret.stl",
                                      "meshes/link.stl", "{outside}"],
                         ids=["up-one", "up-to-root", "absolute", "file-uri", "package-escape", "symlink-out",
                              "absolute-outside"])
def test_meshes_outside_the_urdf_and_package_folders_are_never_opened(filename, tmp_path, opened):
    """A valid mesh beside (not inside) the robot's folder, named every way a file may lead out of it."""
    import trimesh

    secret = tmp_path / "secret.stl"
    trimesh.creation.box(extents=CART_MM).export(secret)
    urdf = write_published_cartpole(tmp_path, cart=filename.format(outside=secret))
    (urdf.parent / "meshes" / "link.stl").symlink_to(secret)
    system = shapeplan.load(urdf)
    p = plan(system, paper_motion("line"), "exact", dt=0.1, motion="line")
    opened.clear()
    with pytest.warns(MeshWarning, match=r"link 'cart': .*(not read|not found).*drawn as its collision box"):
        cmds = commands(playback_html(system, p, package_dirs={"mypkg": tmp_path / "src" / "mypkg"}))
    assert str(secret) not in opened and "/etc/passwd" not in opened
    assert str((urdf.parent / "meshes" / "pole.obj").resolve()) in opened  # the allowed meshes were read
    assert object_of(cmds, "/meshcat/cartpole/visuals/cart_0")["geometry"]["type"] == "BoxGeometry"


def test_an_absolute_path_inside_a_package_folder_is_read(tmp_path):
    mesh = tmp_path / "src" / "mypkg" / "meshes" / "cart.stl"
    urdf = write_published_cartpole(tmp_path, cart=str(mesh))
    system = shapeplan.load(urdf)
    p = plan(system, paper_motion("line"), "exact", dt=0.1, motion="line")
    with pytest.warns(MeshWarning, match="absolute path outside"):
        playback_html(system, p)  # the package folder not given: not read
    with warnings.catch_warnings():
        warnings.simplefilter("error", MeshWarning)
        cmds = commands(playback_html(system, p, package_dirs={"mypkg": mesh.parents[1]}))
    assert mesh_arrays(cmds, "/meshcat/cartpole/visuals/cart_0")[0].shape == (8, 3)


def test_broken_missing_and_unknown_meshes_fall_back_and_a_link_without_collision_gets_its_inertia_box(tmp_path):
    urdf = write_published_cartpole(tmp_path, pole="meshes/missing.stl", tip="meshes/tip.fbx", pole_collision=False)
    (urdf.parent / "meshes" / "broken.stl").write_bytes(b"solid nothing\nendsolid\n")
    urdf.write_text(urdf.read_text().replace("package://mypkg/meshes/cart.stl", "meshes/broken.stl"))
    (urdf.parent / "meshes" / "tip.fbx").write_bytes(b"\0" * 16)
    system = shapeplan.load(urdf)
    p = plan(system, paper_motion("line"), "exact", dt=0.1, motion="line")
    with pytest.warns(MeshWarning) as caught:
        cmds = commands(playback_html(system, p))
    messages = [str(w.message) for w in caught]
    assert len(messages) == 3
    assert "link 'cart': visual mesh 'meshes/broken.stl': " in messages[0] and "holds no triangles" in messages[0]
    assert "link 'pole': visual mesh 'meshes/missing.stl': not found" in messages[1]
    assert messages[1].endswith("drawn as the box of its inertia")
    assert "the format '.fbx' is not supported" in messages[2] and "drawn once" in messages[2]
    # the rod (0.1 kg, I = 1/120 kg m^2 across, 5e-6 along) stands in as the uniform box of its inertia:
    # edges sqrt(6 (I_1 + I_2 - I_3) / m): sqrt(1 - 3e-4) m along the rod, sqrt(3e-4) m across
    box = object_of(cmds, "/meshcat/cartpole/visuals/pole_0")["geometry"]
    edges = [box["width"], box["height"], box["depth"]]
    np.testing.assert_allclose(sorted(edges), [math.sqrt(3e-4)] * 2 + [math.sqrt(1 - 3e-4)], rtol=1e-9)
    assert "/meshcat/cartpole/visuals/pole_1" not in {c["path"] for c in by_type(cmds, "set_object")}
    pole = the_animation(cmds)["/meshcat/cartpole/visuals/pole_0"]
    long_axis = rotation(pole["quaternion"][:1])[0][:, int(np.argmax(edges))]
    hinge = the_animation(cmds)["/meshcat/cartpole/visuals/cart_0"]["position"][0] + [0, 0, HINGE_ABOVE_CART]
    np.testing.assert_allclose(pole["position"][0], hinge + POLE_HALF_LENGTH * np.abs(long_axis), atol=1e-9)


def test_a_package_above_the_urdf_is_named_in_the_hint_and_model_uris_resolve_as_packages(tmp_path, monkeypatch):
    """The usual ROS layout, mypkg/urdf/robot.urdf with package://mypkg/meshes/...: the folder is not read
    unless given, and the warning says which; Gazebo's model://mypkg/... resolves the same way."""
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    urdf = write_published_cartpole(tmp_path)
    package = tmp_path / "src" / "mypkg"
    (package / "urdf").mkdir()
    inside = package / "urdf" / "cartpole.urdf"
    inside.write_text(urdf.read_text().replace('filename="meshes/', 'filename="model://mypkg/../../robot/meshes/'))
    system = shapeplan.load(inside)
    p = plan(system, paper_motion("line"), "exact", dt=0.1, motion="line")
    with pytest.warns(MeshWarning) as caught:
        playback_html(system, p)
    messages = [str(w.message) for w in caught]
    assert any(f"pass --package-dir mypkg={package} " in m for m in messages), messages
    with pytest.warns(MeshWarning) as caught:
        cmds = commands(playback_html(system, p, package_dirs={"mypkg": package}))
    assert [str(w.message).split(": ", 1)[1] for w in caught] == [
        f"link 'pole': visual mesh 'model://mypkg/../../robot/meshes/{m}': it resolves outside the URDF's folder "
        f"and the package folders; not read; {drawn}"
        for m, drawn in (("pole.obj", "drawn as its collision cylinder"),
                         ("tip.dae", "not drawn (the link's stand-in is drawn once)"))]
    assert mesh_arrays(cmds, "/meshcat/cartpole/visuals/cart_0")[0].shape == (8, 3)


def test_a_readable_collision_mesh_stands_in_for_a_missing_visual(tmp_path):
    urdf = write_published_cartpole(tmp_path, cart="meshes/missing.dae")
    text = urdf.read_text()
    start = text.index("<collision>")  # the cart's collision box becomes the package's mesh
    end = text.index("</collision>", start)
    urdf.write_text(text[:start] + '<collision><geometry><mesh filename="package://mypkg/meshes/cart.stl" '
                    'scale="0.001 0.001 0.001"/></geometry>' + text[end:])
    system = shapeplan.load(urdf)
    p = plan(system, paper_motion("line"), "exact", dt=0.1, motion="line")
    with pytest.warns(MeshWarning, match="link 'cart': visual mesh 'meshes/missing.dae': not found .*drawn as its "
                                         "collision mesh$"):
        cmds = commands(playback_html(system, p, package_dirs={"mypkg": tmp_path / "src" / "mypkg"}))
    vertices, _ = mesh_arrays(cmds, "/meshcat/cartpole/visuals/cart_0")
    np.testing.assert_allclose(np.ptp(vertices, axis=0), np.array(CART_MM) * 1e-3, rtol=1e-6)


def test_the_docs_two_wheeler_is_drawn_from_its_package_meshes_and_named_materials():
    """docs/tutorials/urdfs: a material named in one visual colours another; every mesh is in the package."""
    package = REPO / "docs" / "tutorials" / "urdfs" / "two_wheeler_description"
    system = shapeplan.load(package / "urdf" / "two_wheeler.urdf", lock={"*_shoulder": 0.0, "*_elbow": -1.2})
    p = plan(system, paper_motion("line"), "exact", dt=0.05, motion="line")
    with warnings.catch_warnings():
        warnings.simplefilter("error", MeshWarning)
        cmds = commands(playback_html(system, p, package_dirs={"two_wheeler_description": package}))
    root = "/meshcat/two_wheeler/visuals"
    colors = {n: object_of(cmds, f"{root}/{n}_0")["material"]["color"]
              for n in ("left_wheel", "right_wheel", "left_forearm", "right_forearm")}
    assert colors == {"left_wheel": 0x1A1A1A, "right_wheel": 0x1A1A1A,  # tyre, rgba 0.1 0.1 0.1
                      "left_forearm": 0x3366CC, "right_forearm": 0x3366CC}  # arm_blue, rgba 0.2 0.4 0.8
    vertices, _ = mesh_arrays(cmds, f"{root}/base_link_0")
    np.testing.assert_allclose(np.ptp(vertices, axis=0), [0.16, 0.28, 0.5], rtol=1e-6)  # mm, scaled
    assert system.differential is not None and p.extra["drive"] == "differential"  # it steers: the line is in the plane
    wheel = the_animation(cmds)[f"{root}/right_wheel_0"]["position"]
    heading = np.arctan2(*(p.y_desired[-1] - p.y_desired[0])[::-1])
    right = np.array([np.sin(heading), -np.cos(heading)])
    np.testing.assert_allclose(wheel[:, :2] @ right, 0.2, atol=1e-9)  # on its axle, 0.2 m right of the path
    np.testing.assert_allclose(wheel[:, 2], 0.1, atol=1e-9)  # on the floor


@pytest.mark.parametrize("package_dirs, match", [
    (["mypkg"], r"package_dirs must be a dict"),
    ({"": "."}, r"'' is not a package name"),
    ({"my/pkg": "."}, r"'my/pkg' is not a package name"),
    ({"mypkg": "/no/such/folder"}, r"the folder of package 'mypkg', '/no/such/folder', is not a directory"),
])
def test_bad_package_dirs_are_refused_before_any_server(package_dirs, match, cartpole, cartpole_rollout):
    with pytest.raises(shapeplan.InputError, match=match) as info:
        playback_html(cartpole, cartpole_rollout, package_dirs=package_dirs)
    assert info.value.option == "package_dirs"
    assert not meshcat_servers(os.getpid())


@pytest.mark.parametrize("value, match", [("mypkg", "is not NAME=DIR"), ("=.", "is not NAME=DIR"),
                                          ("mypkg=/no/such/folder", "/no/such/folder is not a directory")])
def test_cli_bad_package_dir_is_bad_input(value, match, tmp_path, capsys):
    try:
        code = main(["plan", "cartpole", "line", "--html", str(tmp_path / "p.html"), "--package-dir", value])
    except SystemExit as exc:  # argparse's own exit for a malformed option
        code = exc.code
    assert code == 2
    assert match in capsys.readouterr().err and not (tmp_path / "p.html").exists()


# --------------------------------------------------------------------------- the rolling ball
def _rolled(ballbot, ballbot_plan, corners) -> tuple[ShapePlan, np.ndarray]:
    """A plan whose ball centre runs along straight legs between ``corners`` (K, 2) [m], one per second,
    upright (zero lean); returns it and its sample times of the corners."""
    corners = np.asarray(corners, dtype=float)
    t = np.linspace(0.0, corners.shape[0] - 1.0, 30 * (corners.shape[0] - 1) + 1)
    y = np.column_stack([np.interp(t, np.arange(corners.shape[0]), corners[:, k]) for k in range(2)])
    q_x = np.linalg.solve(ballbot.C_x, (y - ballbot.y0).T).T  # y = C q + y0 with q_s = 0
    zeros = np.zeros_like(q_x)
    record = dataclasses.replace(ballbot_plan, t=t, q_x=q_x, q_s=zeros, y_desired=y, y_planned=y)
    return record, np.arange(corners.shape[0])


def _turn(axis_angle: np.ndarray) -> np.ndarray:
    """Rotation matrix of the rotation vector ``axis_angle`` (3,) (Rodrigues)."""
    angle = np.linalg.norm(axis_angle)
    if angle == 0:
        return np.eye(3)
    k = axis_angle / angle
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


@pytest.mark.parametrize("corners", [[(0, 0), (0.6, 0)], [(0, 0), (0, 0.5), (0.6, 0.5)], [(0, 0), (0.5, 0), (0.5, 0.6)],
                                     [(0, 0), (0.4, 0.4)]],
                         ids=["+x", "+y then +x", "+x then +y", "diagonal"])
def test_the_ball_turns_as_rolling_without_slip(corners, ballbot, ballbot_plan):
    """Each straight leg of length d in direction u turns the ball by d / r about z x u, through its centre,
    and the ball's point touching the floor is at rest."""
    record, corner_t = _rolled(ballbot, ballbot_plan, corners)
    ball = the_animation(commands(playback_html(ballbot, record)))["/meshcat/ballbot/visuals/ball_0"]
    frame_t = ball["frames"] / FPS
    R, centre = rotation(ball["quaternion"]), ball["position"]
    np.testing.assert_allclose(centre[:, 2], BALL_RADIUS, atol=1e-12)
    expected = np.eye(3)
    for k in range(1, len(corners)):
        step = np.subtract(corners[k], corners[k - 1])
        expected = _turn(np.cross([0, 0, 1], [*step, 0]) / BALL_RADIUS) @ expected
        i = int(np.argmin(np.abs(frame_t - corner_t[k])))
        np.testing.assert_allclose(R[i], expected, atol=1e-6)  # to the frames' float32 quaternions
    # a ball-fixed point: the one touching the floor at frame i has zero velocity there; the top one 2 v
    dt = 1 / FPS
    for i in range(1, frame_t.size - 1, 7):
        for height, speed in ((-BALL_RADIUS, 0.0), (BALL_RADIUS, 2.0)):
            point = R[i].T @ [0, 0, height]  # in the ball's frame
            v = ((centre[i + 1] + R[i + 1] @ point) - (centre[i - 1] + R[i - 1] @ point)) / (2 * dt)
            v_centre = np.linalg.norm(centre[i + 1] - centre[i - 1]) / (2 * dt)
            assert abs(np.linalg.norm(v) - speed * v_centre) < 2e-2 * v_centre + 1e-9


def test_a_re_rooted_ballbot_rolls_too(ballbot_plan):
    """The pybullet-style ballbot (body as root, ball on a spherical joint) is re-rooted at its ball by the loader."""
    system = shapeplan.load(REPO / "tests" / "fixtures" / "published" / "ballbot_pybullet.urdf", actuated=["ball_joint"])
    record, _ = _rolled(system, dataclasses.replace(ballbot_plan, robot=system.name), [(0, 0), (0.5, 0), (0.5, 0.6)])
    anim = the_animation(commands(playback_html(system, record)))
    ball, body = anim["/meshcat/ballbot_pybullet/visuals/ball_0"], anim["/meshcat/ballbot_pybullet/visuals/base_link_0"]
    expected = _turn(np.cross([0, 0, 1], [0, 0.6, 0]) / BALL_RADIUS) @ _turn(np.cross([0, 0, 1], [0.5, 0, 0]) / BALL_RADIUS)
    np.testing.assert_allclose(rotation(ball["quaternion"][-1:])[0], expected, atol=1e-6)
    np.testing.assert_allclose(ball["position"][-1], [0.5, 0.6, BALL_RADIUS], atol=1e-9)
    # upright, the body's cylinder (centred 0.45 m above its frame, 0.25 m above the ball centre) is above the ball
    np.testing.assert_allclose(body["position"] - ball["position"], [[0, 0, 0.70]] * len(body["position"]), atol=1e-9)


def test_locked_joints_hold_their_links_at_the_locked_pose(tmp_path):
    import pinocchio as pin

    text = (REPO / "tests" / "fixtures" / "conventions" / "gazebo_two_wheeler.urdf").read_text()
    urdf = tmp_path / "two_wheeler.urdf"
    urdf.write_text(text.replace('<link name="arm_lower">',
                                 '<link name="arm_lower">\n    <visual><origin xyz="0.16 0 0"/>'
                                 '<geometry><sphere radius="0.03"/></geometry></visual>', 1))
    (tmp_path / "two_wheeler.shapeplan.toml").write_text(
        (REPO / "tests" / "fixtures" / "conventions" / "gazebo_two_wheeler.shapeplan.toml").read_text())
    system = shapeplan.load(urdf, lock={"arm_*": 0.3})
    p = plan(system, paper_motion("line"), "exact", dt=0.05, motion="line")
    anim = the_animation(commands(playback_html(system, p)))
    hand = anim["/meshcat/gazebo_two_wheeler/visuals/arm_lower_0"]["position"]
    # the file's own model, arms free, set to the same base_x and lean with both arm joints at 0.3 rad
    full = pin.buildModelFromUrdf(str(urdf))
    data = full.createData()
    reduced = system.to_configuration(p.q[:1])[0]
    q = pin.neutral(full)
    for name in ("base_x", "lean", "wheel_joint"):
        jf, jr = full.joints[full.getJointId(name)], system.model.joints[system.model.getJointId(name)]
        q[jf.idx_q:jf.idx_q + jf.nq] = reduced[jr.idx_q:jr.idx_q + jr.nq]
    for name in ("arm_shoulder", "arm_elbow"):
        q[full.joints[full.getJointId(name)].idx_q] = 0.3
    pin.framesForwardKinematics(full, data, q)
    expected = data.oMf[full.getFrameId("arm_lower")].act(np.array([0.16, 0.0, 0.0]))
    np.testing.assert_allclose(hand[0], expected, atol=1e-9)


def test_a_file_without_visuals_is_drawn_by_its_collisions():
    system = shapeplan.load(REPO / "tests" / "fixtures" / "conventions" / "gazebo_two_wheeler.urdf", lock={"arm_*": 0})
    p = plan(system, paper_motion("line"), "exact", dt=0.05, motion="line")
    cmds = commands(playback_html(system, p))
    wheel = object_of(cmds, "/meshcat/gazebo_two_wheeler/visuals/wheel_link_0")
    assert wheel["geometry"]["type"] == "CylinderGeometry"
    assert (wheel["geometry"]["radiusTop"], wheel["geometry"]["height"]) == pytest.approx((0.08, 0.39))
    np.testing.assert_allclose(the_animation(cmds)["/meshcat/gazebo_two_wheeler/visuals/wheel_link_0"]["position"][:, 2],
                               0.08, atol=1e-12)  # the wheel stands on the floor


def test_drakes_namespace_and_a_mesh_page_stay_self_contained(published):
    """Drake's default XML namespace hides nothing from the scene; a page with meshes links to nothing."""
    system = shapeplan.load(REPO / "tests" / "fixtures" / "conventions" / "drake_cartpole.urdf")
    p = plan(system, paper_motion("line"), "exact", dt=0.05, motion="line")
    cmds = commands(playback_html(system, p))
    cart = object_of(cmds, "/meshcat/CartPole/visuals/cart_0")
    assert cart["geometry"]["type"] == "BoxGeometry" and cart["material"]["color"] == 0x00FF00
    assert object_of(cmds, "/meshcat/CartPole/visuals/pole_0")["geometry"]["type"] == "CylinderGeometry"
    urdf, system, p = published
    html = playback_html(system, p, package_dirs={"mypkg": urdf.parents[1] / "src" / "mypkg"})
    links = _Links()
    links.feed(html)
    assert links.urls == [] and all(u.startswith("data:") for u in re.findall(r'fetch\("([^"]{0,40})', html))


# --------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("call", [playback_html, serve, lambda s, r, **kw: write_html(s, r, "never.html", **kw)])
@pytest.mark.parametrize("args, error, match", [
    (lambda b, p, c, r: (b, "plan.npz"), TypeError, r"record must be a ShapePlan .* or a Rollout .*got str"),
    (lambda b, p, c, r: ("ballbot", p), TypeError, r"system must be a shapeplan System .*got str"),
    (lambda b, p, c, r: (b, r), ValueError, r"the Rollout is for robot 'cartpole', not 'ballbot'"),
    (lambda b, p, c, r: (c, p), ValueError, r"the ShapePlan is for robot 'ballbot', not 'cartpole'"),
])
def test_bad_records_are_refused_before_any_server(call, args, error, match, ballbot, ballbot_plan, cartpole,
                                                   cartpole_rollout, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(error, match=match):
        call(*args(ballbot, ballbot_plan, cartpole, cartpole_rollout))
    assert not meshcat_servers(os.getpid())
    assert not (tmp_path / "never.html").exists()


@pytest.mark.parametrize("fps", [0, -30, math.nan, math.inf, 1000, True, "30"])
def test_the_frame_rate_is_checked(fps, ballbot, ballbot_plan):
    with pytest.raises(ValueError, match=r"fps must be a number of frames per second in \(0, 240\]"):
        playback_html(ballbot, ballbot_plan, fps=fps)


def test_malformed_records_are_refused(cartpole, cartpole_rollout):
    with pytest.raises(ValueError, match=r"y_desired has shape \(\d+, 2\); expected \(\d+, 1\)"):
        playback_html(cartpole, dataclasses.replace(cartpole_rollout, y_desired=np.zeros((cartpole_rollout.t.size, 2))))
    with pytest.raises(ValueError, match="times are not strictly increasing"):
        playback_html(cartpole, dataclasses.replace(cartpole_rollout, t=cartpole_rollout.t[::-1].copy()))
    q = np.full_like(cartpole_rollout.q, np.nan)
    with pytest.raises(ValueError, match=r"has 0 finite sample\(s\)"):
        playback_html(cartpole, dataclasses.replace(cartpole_rollout, q=q))


# --------------------------------------------------------------------------- no server left behind
def test_building_a_page_leaves_no_server_behind(cartpole, cartpole_rollout):
    before = meshcat_servers(os.getpid())
    playback_html(cartpole, cartpole_rollout)
    assert meshcat_servers(os.getpid()) == before == set()


_SERVE = """
import shapeplan
from shapeplan.planning.planner import plan
from shapeplan.planning.trajectories import paper_motion
from shapeplan.view.visualize import serve

system = shapeplan.load("cartpole")
serve(system, plan(system, paper_motion("line"), dt=0.05, motion="line"))
print("serve returned", flush=True)
"""


def _ctrl_c_as_in_a_terminal() -> None:
    """The child's SIGINT at its default, as a terminal gives it: a test process that ignores SIGINT (one
    of its worker pools may) would pass that on, and Python does not turn an ignored SIGINT into Ctrl-C."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _stop_and_check(proc: subprocess.Popen, url: str, sig: int) -> None:
    """The viewer answers at ``url``; after ``sig`` the process exits 0 and its server is gone."""
    servers = meshcat_servers(proc.pid)
    assert servers, "serve started no meshcat server"
    with urllib.request.urlopen(url, timeout=10) as response:  # loopback only
        assert response.status == 200 and b"meshcat" in response.read().lower()
    proc.send_signal(sig)
    try:
        out, err = proc.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise
    assert proc.returncode == 0, err
    deadline = time.monotonic() + 5
    while any(alive(pid) for pid in servers) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(alive(pid) for pid in servers), f"left behind: {servers}"
    return out


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_serve_plays_until_stopped_and_leaves_no_server(sig):
    proc = subprocess.Popen([sys.executable, "-c", _SERVE], cwd=REPO, text=True, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, preexec_fn=_ctrl_c_as_in_a_terminal)
    _, match = read_until(proc, r"playing cartpole line at (http://127\.0\.0\.1:\d+/static/) \(Ctrl-C to stop\)", 60)
    out = _stop_and_check(proc, match.group(1), sig)
    assert "serve returned" in out


def test_cli_view_prints_the_summary_then_serves(tmp_path):
    proc = subprocess.Popen([sys.executable, "-m", "shapeplan", "plan", "cartpole", "line", "--dt", "0.05", "--json",
                             "--view"], cwd=REPO, text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            preexec_fn=_ctrl_c_as_in_a_terminal)
    _, match = read_until(proc, r"at (http://127\.0\.0\.1:\d+/static/)", 60)
    out = _stop_and_check(proc, match.group(1), signal.SIGINT)
    assert json.loads(out)["success"] is True  # stdout stays one JSON object: the URL went to stderr


# --------------------------------------------------------------------------- CLI
def test_cli_html_writes_and_refuses_to_overwrite(tmp_path, capsys):
    page = tmp_path / "out" / "cartpole.html"
    args = ["plan", "cartpole", "line", "--dt", "0.05", "--html", str(page)]
    assert main(args) == 0
    assert f"playback written to {page}" in capsys.readouterr().out
    written = page.read_text(encoding="utf-8")
    assert "/meshcat/paths/planned" in {c["path"] for c in commands(written)}
    page.write_text("keep me", encoding="utf-8")
    assert main(args) == 2
    assert "exists; pass --force to overwrite it" in capsys.readouterr().err
    assert page.read_text(encoding="utf-8") == "keep me"
    assert main(args + ["--force", "--json"]) == 0
    json.loads(capsys.readouterr().out)  # meshcat's own URL printout does not reach stdout
    assert page.read_text(encoding="utf-8").lstrip().startswith("<!DOCTYPE html>")


def test_cli_simulate_html(tmp_path, capsys):
    page = tmp_path / "rollout.html"
    assert main(["simulate", "cartpole", "line", "--dt", "0.05", "--duration", "1", "--html", str(page)]) == 0
    assert "/meshcat/paths/simulated" in {c["path"] for c in commands(page.read_text(encoding="utf-8"))}
    assert main(["simulate", "cartpole", "line", "--duration", "1", "--html", str(page)]) == 2
    assert "exists; pass --force" in capsys.readouterr().err


def test_importing_costs_no_meshcat():
    code = ("import sys, shapeplan.cli, shapeplan.view.visualize; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('meshcat', 'zmq', 'tornado') "
            "or m.startswith('pinocchio.visualize')))")
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_every_parameter_is_documented():
    for name in visualize.__all__:
        obj = getattr(visualize, name)
        if callable(obj) and not isinstance(obj, type):
            doc = inspect.getdoc(obj)
            for param in inspect.signature(obj).parameters:
                assert param in doc, f"{name}: parameter {param!r} is not documented"
