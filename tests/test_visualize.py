"""shapeplan.visualize: the playback HTML holds the robot, its paths and a real-time animation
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
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

import shapeplan
from shapeplan import visualize
from shapeplan.cli import main
from shapeplan.planner import plan
from shapeplan.simulation import simulate
from shapeplan.trajectories import paper_motion
from shapeplan.visualize import DESIRED_Z, TRACE_Z, playback_html, serve, write_html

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
    """The node path of each visual geometry, as pinocchio's MeshcatVisualizer names it."""
    import pinocchio as pin

    visual = pin.buildGeomFromUrdf(system.model, str(system.path), pin.GeometryType.VISUAL,
                                   package_dirs=[str(system.path.parent)])
    return [f"/meshcat/{system.name}/visuals/{obj.name}" for obj in visual.geometryObjects]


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


def test_a_missing_mesh_is_bad_input_naming_the_file(tmp_path, capsys):
    text = (REPO / "robots" / "cartpole" / "cartpole.urdf").read_text()
    urdf = tmp_path / "meshcart.urdf"
    urdf.write_text(text.replace('<geometry><box size="0.4 0.2 0.1"/></geometry>',
                                 '<geometry><mesh filename="package://nowhere/cart.stl"/></geometry>', 1))
    assert main(["plan", str(urdf), "line", "--dt", "0.05", "--html", str(tmp_path / "p.html")]) == 2
    err = capsys.readouterr().err
    assert f"{urdf}: cannot read the visual geometry" in err and "package://nowhere/cart.stl" in err


# --------------------------------------------------------------------------- no server left behind
def test_building_a_page_leaves_no_server_behind(cartpole, cartpole_rollout):
    before = meshcat_servers(os.getpid())
    playback_html(cartpole, cartpole_rollout)
    assert meshcat_servers(os.getpid()) == before == set()


_SERVE = """
import shapeplan
from shapeplan.planner import plan
from shapeplan.trajectories import paper_motion
from shapeplan.visualize import serve

system = shapeplan.load("cartpole")
serve(system, plan(system, paper_motion("line"), dt=0.05, motion="line"))
print("serve returned", flush=True)
"""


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
                            stderr=subprocess.PIPE)
    _, match = read_until(proc, r"playing cartpole line at (http://127\.0\.0\.1:\d+/static/) \(Ctrl-C to stop\)", 60)
    out = _stop_and_check(proc, match.group(1), sig)
    assert "serve returned" in out


def test_cli_view_prints_the_summary_then_serves(tmp_path):
    proc = subprocess.Popen([sys.executable, "-m", "shapeplan", "plan", "cartpole", "line", "--dt", "0.05", "--json",
                             "--view"], cwd=REPO, text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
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
    code = ("import sys, shapeplan.cli, shapeplan.visualize; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('meshcat', 'zmq', 'tornado') "
            "or m.startswith('pinocchio.visualize')))")
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_every_parameter_is_documented():
    for name in visualize.__all__:
        obj = getattr(visualize, name)
        if callable(obj):
            doc = inspect.getdoc(obj)
            for param in inspect.signature(obj).parameters:
                assert param in doc, f"{name}: parameter {param!r} is not documented"
