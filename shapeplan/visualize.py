"""Playback of a plan or a rollout in meshcat: one self-contained HTML file, or a live viewer.

A *motion record* is a :class:`~shapeplan.shape_plan.ShapePlan` or a
:class:`~shapeplan.rollout.Rollout`; every function here takes either, for any robot that
:func:`shapeplan.load` accepts. The scene holds

* the robot's visual geometry from its URDF (``<robot>/visuals/<geometry>``, the node names
  of :class:`pinocchio.visualize.MeshcatVisualizer`), animated in real time;
* the desired output path drawn on the floor (``paths/desired``, at ``DESIRED_Z``), and the
  planned output of a plan (``paths/planned``) or the simulated output of a rollout
  (``paths/simulated``), at ``TRACE_Z``;
* meshcat's floor grid, and a camera placed to frame the whole motion.

meshcat (a dependency of shapeplan) and Pinocchio's meshcat viewer are imported only when a
function here is called, so ``import shapeplan.visualize`` costs nothing.

    >>> from shapeplan.visualize import write_html
    >>> write_html(system, p, "playback.html")     # doctest: +SKIP
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import signal
import sys
import threading
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from .errors import ModelError
from .rollout import Rollout
from .shape_plan import ShapePlan
from .system import System

__all__ = ["playback_html", "write_html", "serve", "DESIRED_Z", "TRACE_Z", "MAX_FPS"]

#: Height of the desired path above the floor [m] (clear of the grid, below the trace).
DESIRED_Z = 0.002
#: Height of the planned or simulated output trace above the floor [m].
TRACE_Z = 0.004
#: Largest accepted frame rate [1/s].
MAX_FPS = 240.0

_DESIRED_COLOR = 0xF2F2F2  # near white: the reference
_TRACE_COLOR = 0xFF7F0E  # orange: what the plan or the robot did
_MAX_LINE_POINTS = 4000  # per path; finer than any screen, keeps the HTML small
_FOV_Y = 75.0  # [deg], meshcat 0.3.2's default perspective camera
_VIEW = np.array([0.35, -1.0, 0.6]) / np.linalg.norm([0.35, -1.0, 0.6])  # target -> camera, world Z up
_MIN_DISTANCE, _MAX_DISTANCE = 1.5, 90.0  # [m]: the camera's far plane is at 100 m
_MARGIN = 0.85  # fraction of the field of view the motion may fill
_ASPECT = 4 / 3  # narrowest window (width / height) the framing is computed for


# --------------------------------------------------------------------------- the scene as data
@dataclass(frozen=True)
class _Playback:
    """Everything the viewer is sent, computed before any server is started.

    Attributes:
        root: Root node of the robot in the viewer.
        t: Record time of each frame [s], (F,), at ``fps`` from the record's first sample.
        placements: World placement of each visual geometry at each frame, (F, G, 4, 4).
        paths: Node name -> (points (K, 3) in [m], colour).
        centre: World point the camera orbits [m], (3,).
        camera: Camera position relative to ``centre`` in meshcat's Y-up camera frame [m], (3,).
        fps: Frames per second of the animation [1/s].
    """

    root: str
    t: np.ndarray
    placements: np.ndarray
    paths: dict
    centre: np.ndarray
    camera: np.ndarray
    fps: float


def _meshcat():
    """meshcat and Pinocchio's MeshcatVisualizer, imported on first use."""
    try:
        with warnings.catch_warnings():  # meshcat 0.3.2 imports a module pyzmq deprecates; not ours to fix
            warnings.filterwarnings("ignore", message="zmq.eventloop.ioloop is deprecated", category=DeprecationWarning)
            import meshcat
            import meshcat.animation  # noqa: F401  (submodules used below)
            import meshcat.geometry  # noqa: F401
            from pinocchio.visualize import MeshcatVisualizer
    except ImportError as exc:
        raise ImportError(
            "shapeplan.visualize needs meshcat, which is not installed; install it with: pip install 'meshcat>=0.3.2'"
        ) from exc
    return meshcat, MeshcatVisualizer


def _record_arrays(system, record, fps) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Validate the inputs; return ``t`` (N,), ``q`` (N, n), ``y_desired`` and the trace (N, p)."""
    if not isinstance(system, System):
        raise TypeError(f"system must be a shapeplan System (from shapeplan.load), got {type(system).__name__}")
    if not isinstance(record, (ShapePlan, Rollout)):
        raise TypeError(
            "record must be a ShapePlan (from shapeplan.planner.plan) or a Rollout "
            f"(from shapeplan.simulation.simulate), got {type(record).__name__}"
        )
    kind = type(record).__name__
    if record.robot != system.name:
        raise ValueError(f"the {kind} is for robot {record.robot!r}, not {system.name!r}")
    if isinstance(fps, bool) or not isinstance(fps, (int, float)) or not (0 < fps <= MAX_FPS):
        raise ValueError(f"fps must be a number of frames per second in (0, {MAX_FPS:g}], got {fps!r}")
    if system.path is None:
        raise ValueError(f"{system.name} has no URDF file to read its visual geometry from")
    t = np.asarray(record.t, dtype=float)
    q = np.asarray(record.q, dtype=float)
    y_desired = np.asarray(record.y_desired, dtype=float)
    trace = np.asarray(record.y_planned if isinstance(record, ShapePlan) else record.y, dtype=float)
    p = len(system.output_axes)
    if t.ndim != 1 or q.shape != (t.size, system.n):
        raise ValueError(f"the {kind}'s t and q have shapes {t.shape} and {q.shape}; expected (N,) and (N, {system.n})")
    for name, y in (("y_desired", y_desired), ("output trace", trace)):
        if y.shape != (t.size, p):
            raise ValueError(f"the {kind}'s {name} has shape {y.shape}; expected ({t.size}, {p})")
    # a rollout that fell may end in a non-finite state: play it up to its last finite one
    finite = np.all(np.isfinite(q), axis=1) & np.isfinite(t)
    n_ok = t.size if finite.all() else int(np.argmin(finite))
    if n_ok < 2:
        raise ValueError(f"the {kind} has {n_ok} finite sample(s); at least 2 are needed to play it")
    t, q, y_desired, trace = t[:n_ok], q[:n_ok], y_desired[:n_ok], trace[:n_ok]
    if np.any(np.diff(t) <= 0):
        raise ValueError(f"the {kind}'s times are not strictly increasing")
    return t, q, y_desired, trace


def _visual_model(system: System) -> pin.GeometryModel:
    """The URDF's visual geometry; meshes are looked up beside the URDF (``package://`` too)."""
    try:
        return pin.buildGeomFromUrdf(
            system.model, str(system.path), pin.GeometryType.VISUAL, package_dirs=[str(system.path.parent)]
        )
    except ValueError as exc:  # Pinocchio's signal of a missing or unreadable mesh
        raise ModelError(f"cannot read the visual geometry: {exc} (meshes are looked up in "
                         f"{system.path.parent})", path=system.path) from None


def _frames(system: System, t: np.ndarray, q: np.ndarray, fps: float) -> tuple[np.ndarray, np.ndarray]:
    """Frame times [s] (F,) at ``fps`` over the record, and configurations (F, nq).

    The record's coordinates are interpolated linearly, then mapped to Pinocchio's
    configurations by the System (so continuous joints stay on their circle).
    """
    n_frames = int(math.floor((t[-1] - t[0]) * fps + 1e-9)) + 1
    tf = t[0] + np.arange(n_frames) / fps
    qf = np.column_stack([np.interp(tf, t, q[:, k]) for k in range(q.shape[1])])
    return tf, system.to_configuration(qf)


def _placements(system: System, visual: pin.GeometryModel, configurations: np.ndarray) -> np.ndarray:
    """World placement of every visual geometry at every configuration, (F, G, 4, 4)."""
    data, gdata = system.model.createData(), visual.createData()
    out = np.empty((configurations.shape[0], visual.ngeoms, 4, 4))
    for i, qf in enumerate(configurations):
        pin.forwardKinematics(system.model, data, qf)
        pin.updateGeometryPlacements(system.model, data, visual, gdata)
        for g in range(visual.ngeoms):
            out[i, g] = gdata.oMg[g].homogeneous
    return out


def _on_floor(system: System, y: np.ndarray, off_axis: np.ndarray, z: float) -> np.ndarray:
    """Ground-plane output (N, p) -> points (N, 3) [m] at height ``z``.

    Components the output does not track (y of a planar robot) are taken from ``off_axis``.
    """
    points = np.tile(np.asarray(off_axis, dtype=float), (y.shape[0], 1))
    for i, axis in enumerate(system.output_axes):
        points[:, "xy".index(axis)] = y[:, i]
    points[:, 2] = z
    step = max(1, math.ceil(y.shape[0] / _MAX_LINE_POINTS))
    return points[np.r_[np.arange(0, y.shape[0], step), y.shape[0] - 1]] if step > 1 else points


def _extent(visual: pin.GeometryModel, placements: np.ndarray) -> np.ndarray:
    """Points (F*G*2, 3) [m] bounding the space the robot sweeps (centre of each geometry ± its radius)."""
    centres, radii = [], []
    for g, obj in enumerate(visual.geometryObjects):
        geometry = obj.geometry
        geometry.computeLocalAABB()
        local = np.append(np.asarray(geometry.aabb_center, dtype=float), 1.0)
        centres.append(placements[:, g] @ local)
        radii.append(float(geometry.aabb_radius))  # meshes are loaded scaled: no meshScale here
    points = []
    for c, r in zip(centres, radii):
        points += [c[:, :3] - r, c[:, :3] + r]
    return np.concatenate(points)


def _camera(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Orbit centre (3,) and camera position (3,) that keep ``points`` (K, 3) in view [m].

    The camera looks at the centre of the points' bounding box from the direction ``_VIEW``,
    from the smallest distance at which every point projects inside ``_MARGIN`` of meshcat's
    frustum for a window of aspect ``_ASPECT`` (wider windows show more around it). The
    position is returned in meshcat's camera frame, which is three.js' Y-up: world
    (x, y, z) is (x, z, -y) there.
    """
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre = 0.5 * (lo + hi)
    rel = points - centre
    forward = -_VIEW
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    tan_y = _MARGIN * math.tan(math.radians(_FOV_Y / 2))
    tan_x = _ASPECT * tan_y
    distance = _MAX_DISTANCE
    for d in np.geomspace(_MIN_DISTANCE, _MAX_DISTANCE, 400):
        ray = rel - d * _VIEW
        depth = ray @ forward
        if np.all(depth > 0) and np.all(np.abs(ray @ right) <= tan_x * depth) and np.all(
            np.abs(ray @ up) <= tan_y * depth
        ):
            distance = float(d)
            break
    x, y, z = distance * _VIEW
    return centre, np.array([x, z, -y])


def _playback(system, record, fps) -> tuple[_Playback, pin.GeometryModel]:
    t, q, y_desired, trace = _record_arrays(system, record, fps)
    visual = _visual_model(system)
    tf, configurations = _frames(system, t, q, fps)
    placements = _placements(system, visual, configurations)
    data = system.model.createData()
    pin.framesForwardKinematics(system.model, data, configurations[0])
    off_axis = data.oMf[system.model.getFrameId(system.output_link)].translation
    trace_name = "planned" if isinstance(record, ShapePlan) else "simulated"
    paths = {
        "desired": (_on_floor(system, y_desired, off_axis, DESIRED_Z), _DESIRED_COLOR),
        trace_name: (_on_floor(system, trace, off_axis, TRACE_Z), _TRACE_COLOR),
    }
    centre, camera = _camera(np.concatenate([_extent(visual, placements), *(pts for pts, _ in paths.values())]))
    root = system.name.replace("/", "_") or "robot"
    scene = _Playback(root=root, t=tf, placements=placements, paths=paths, centre=centre, camera=camera,
                      fps=float(fps))
    return scene, visual


# --------------------------------------------------------------------------- the viewer side
def _start_viewer(meshcat):
    """A meshcat Visualizer with its own local server (its URL printout swallowed)."""
    with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints its URL to stdout, which may be JSON
        return meshcat.Visualizer()


def _stop_viewer(viewer) -> None:
    """Kill the viewer's server process and wait for it: meshcat itself only does so at exit."""
    window = viewer.window
    try:
        window.zmq_socket.close(linger=0)
    finally:
        proc = window.server_proc
        if proc is not None:
            proc.kill()
            proc.wait()


def _load(viewer, system: System, visual: pin.GeometryModel, scene: _Playback, visualizer_class) -> None:
    """Send the robot, the paths, the camera and the animation to ``viewer``."""
    import meshcat.animation
    import meshcat.geometry as mg
    import meshcat.transformations as tf

    viz = visualizer_class(system.model, None, visual)  # no collision model: only what is drawn
    viz.initViewer(viewer=viewer)
    viz.loadViewerModel(rootNodeName=scene.root)
    nodes = [viz.getViewerNodeName(obj, pin.GeometryType.VISUAL) for obj in visual.geometryObjects]
    for name, (points, color) in scene.paths.items():
        viewer[f"paths/{name}"].set_object(
            mg.Line(mg.PointsGeometry(points.T.astype(np.float32)), mg.LineBasicMaterial(color=color, linewidth=2))
        )
    # meshcat 0.3.2's camera orbits the scene origin and no command moves that target, so the
    # scene (robot, paths, grid, axes) is shifted to put the motion's centre there instead.
    shift = tf.translation_matrix(-scene.centre)
    for node in ("/meshcat", "/Grid", "/Axes"):
        viewer[node].set_transform(shift)
    viewer["/Cameras/default/rotated/<object>"].set_property("position", scene.camera.tolist())
    for g, node in enumerate(nodes):  # the first frame, with a mesh's scale (animation frames carry none)
        scale = np.diag(np.append(visual.geometryObjects[g].meshScale, 1.0))
        viewer[node].set_transform(scene.placements[0, g] @ scale)
    animation = meshcat.animation.Animation(default_framerate=scene.fps)
    for k in range(scene.t.size):
        with animation.at_frame(viewer, k) as frame:
            for g, node in enumerate(nodes):
                frame[node].set_transform(scene.placements[k, g])
    viewer.set_animation(animation, play=True, repetitions=math.inf)  # loop until the page is closed


def playback_html(system: System, record: ShapePlan | Rollout, *, fps: float = 30) -> str:
    """One self-contained HTML page that plays ``record`` offline, looping, in real time.

    The page inlines meshcat's viewer JavaScript (about 0.9 MB) and the scene; it loads
    nothing from the network. A short-lived local meshcat server builds it and is stopped
    before returning.

    Args:
        system: The robot (from :func:`shapeplan.load`); its URDF gives the visual geometry.
        record: A :class:`~shapeplan.shape_plan.ShapePlan` or a :class:`~shapeplan.rollout.Rollout`
            of that robot. A rollout that ends in a non-finite state plays up to its last finite one.
        fps: Frames per second of the animation [1/s], in (0, ``MAX_FPS``]; frames are
            resampled from the record's time grid, one second of motion per second of playback.

    Returns:
        The HTML text.

    Raises:
        TypeError: ``system`` or ``record`` is not of the expected type.
        ValueError: The record is for another robot, is malformed, or ``fps`` is out of range.
        ModelError: A mesh of the URDF's visual geometry cannot be found or read.
    """
    scene, visual = _playback(system, record, fps)  # validate and compute before starting a server
    meshcat, MeshcatVisualizer = _meshcat()
    viewer = _start_viewer(meshcat)
    try:
        _load(viewer, system, visual, scene, MeshcatVisualizer)
        return viewer.static_html()
    finally:
        _stop_viewer(viewer)


def write_html(system: System, record: ShapePlan | Rollout, path: str | os.PathLike, *, fps: float = 30) -> Path:
    """Write :func:`playback_html` to ``path`` (overwriting it); returns the path written.

    Args:
        system, record, fps: As for :func:`playback_html`.
        path: Output file (``.html``); its folder must exist.
    """
    html = playback_html(system, record, fps=fps)
    path = Path(path)
    path.write_text(html, encoding="utf-8")
    return path


class _Stop(Exception):
    """Raised in the main thread by SIGTERM while :func:`serve` blocks."""


def serve(system: System, record: ShapePlan | Rollout, *, fps: float = 30, open_browser: bool = False) -> None:
    """Play ``record`` in a live meshcat viewer on 127.0.0.1 until Ctrl-C (or SIGTERM).

    Starts meshcat's local server, loads the scene, prints the viewer's URL on stderr (so that
    stdout stays clean for ``--json``), and blocks. On Ctrl-C or SIGTERM it returns normally;
    in every case the server process is killed and waited for before returning. (Called from
    a thread other than the main one it cannot see Ctrl-C and blocks until the process ends;
    meshcat's exit hook then stops the server.)

    Args:
        system, record, fps: As for :func:`playback_html`.
        open_browser: Also open the URL in the default web browser.

    Raises:
        TypeError, ValueError, ModelError: As for :func:`playback_html`, before any server is started.
    """
    scene, visual = _playback(system, record, fps)
    meshcat, MeshcatVisualizer = _meshcat()
    in_main = threading.current_thread() is threading.main_thread()
    previous = signal.getsignal(signal.SIGTERM) if in_main else None

    def stop(signum, frame):
        raise _Stop

    viewer = None
    try:
        if in_main:  # SIGTERM would otherwise end Python without running the finally below
            signal.signal(signal.SIGTERM, stop)
        viewer = _start_viewer(meshcat)
        _load(viewer, system, visual, scene, MeshcatVisualizer)
        print(f"shapeplan: playing {record.robot} {record.motion} at {viewer.url()} (Ctrl-C to stop)",
              file=sys.stderr, flush=True)
        if open_browser:
            viewer.open()
        while True:
            time.sleep(3600)
    except (KeyboardInterrupt, _Stop):
        pass
    finally:
        if in_main:
            signal.signal(signal.SIGTERM, previous if previous is not None else signal.SIG_DFL)
        if viewer is not None:
            _stop_viewer(viewer)
