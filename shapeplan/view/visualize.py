"""Playback of a plan or a rollout in meshcat: one self-contained HTML file, or a live viewer.

A *motion record* is a :class:`~shapeplan.planning.shape_plan.ShapePlan` or a
:class:`~shapeplan.loop.rollout.Rollout`; every function here takes either, for any robot that
:func:`shapeplan.load` accepts. The scene holds

* the robot's visual geometry (``<robot>/visuals/<link>_<k>`` for the k-th ``<visual>`` of a
  link, Pinocchio's names), read from the URDF text the model was built from
  (``System.urdf_xml``), animated in real time. Boxes, spheres and cylinders are drawn as
  such; STL, OBJ and DAE meshes (relative paths, ``package://``) are loaded with trimesh and
  sent as triangles, so the page needs no file. Meshes are read only from the URDF's folder
  and the package folders (``package_dirs``, ``ROS_PACKAGE_PATH``); any other is drawn as
  its link's collision primitive, with a :class:`~.robot_geometry.MeshWarning`;
* the desired output path drawn on the floor (``paths/desired``, at ``DESIRED_Z``), and the
  planned output of a plan (``paths/planned``) or the simulated output of a rollout
  (``paths/simulated``), at ``TRACE_Z``;
* meshcat's floor grid, and a camera placed to frame the whole motion.

A ball that rolls on the floor (a ballbot's) turns as rolling without slip turns it, about
``ẑ × v``: joint angles cannot hold that orientation, since rolling is not integrable. A
two-wheeler's plan or rollout in the plane (``extra["drive"] == "differential"``) plays on its
drive's model (``system.differential.model``): it drives the path in the plane and turns, each
wheel rolling at its own rate (:mod:`.stage`); the paths are drawn in both floor axes.

meshcat (a dependency of shapeplan), and trimesh and yourdfpy (for meshes) are imported
only when a function here is called, so ``import shapeplan.view.visualize`` costs nothing.

This module is the meshcat side: the page, the file and the live viewer. The geometry is
read by :mod:`.robot_geometry`, the frames computed by :mod:`.animation`, the camera placed
by :mod:`.camera`, all before any server is started.

    >>> from shapeplan.view.visualize import write_html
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
from pathlib import Path

import numpy as np

from ..loop.rollout import Rollout
from ..model.system import System
from ..planning.shape_plan import ShapePlan
from .animation import DESIRED_Z, MAX_FPS, TRACE_Z, _Playback, _playback
from .robot_geometry import MeshWarning, _Drawable

__all__ = ["playback_html", "write_html", "serve", "MeshWarning", "DESIRED_Z", "TRACE_Z", "MAX_FPS"]


def _meshcat():
    """meshcat, imported on first use."""
    try:
        with warnings.catch_warnings():  # meshcat 0.3.2 imports a module pyzmq deprecates; not ours to fix
            warnings.filterwarnings("ignore", message="zmq.eventloop.ioloop is deprecated", category=DeprecationWarning)
            import meshcat
            import meshcat.animation  # noqa: F401  (submodules used below)
            import meshcat.geometry  # noqa: F401
    except ImportError as exc:
        raise ImportError(
            "shapeplan.view.visualize needs meshcat, which is not installed; install it with: pip install 'meshcat>=0.3.2'"
        ) from exc
    return meshcat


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


def _meshcat_object(mg, drawable: _Drawable):
    """The meshcat object of a drawable: its node's transform is the shape's URDF placement."""
    shape = drawable.shape
    material = mg.MeshPhongMaterial(color=drawable.color, opacity=drawable.opacity,
                                    **({"flatShading": True} if shape.kind == "mesh" else {}))  # no normals sent
    if shape.kind == "box":
        geometry = mg.Box(list(shape.size))
    elif shape.kind == "sphere":
        geometry = mg.Sphere(shape.size[0])
    elif shape.kind == "cylinder":
        geometry = _ZCylinder(mg)(shape.size[1], shape.size[0])
    else:
        geometry = mg.TriangularMeshGeometry(shape.vertices, shape.faces)
    return mg.Mesh(geometry, material)


def _ZCylinder(mg):
    """meshcat's cylinder turned from its y axis to URDF's z axis (in the object, not the node)."""
    turn = np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])
    return type("ZCylinder", (mg.Cylinder,), {"intrinsic_transform": lambda self: turn})


def _load(viewer, scene: _Playback) -> None:
    """Send the robot, the paths, the camera and the animation to ``viewer``."""
    import meshcat.animation
    import meshcat.geometry as mg
    import meshcat.transformations as tf

    nodes = [f"{scene.root}/visuals/{d.name}" for d in scene.drawables]
    for g, (node, drawable) in enumerate(zip(nodes, scene.drawables)):
        viewer[node].set_object(_meshcat_object(mg, drawable))
        viewer[node].set_transform(scene.placements[0, g])  # the first frame, before the animation plays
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
    animation = meshcat.animation.Animation(default_framerate=scene.fps)
    for k in range(scene.t.size):
        with animation.at_frame(viewer, k) as frame:
            for g, node in enumerate(nodes):
                frame[node].set_transform(scene.placements[k, g])
    viewer.set_animation(animation, play=True, repetitions=math.inf)  # loop until the page is closed


def playback_html(system: System, record: ShapePlan | Rollout, *, fps: float = 30,
                  package_dirs: dict | None = None) -> str:
    """One self-contained HTML page that plays ``record`` offline, looping, in real time.

    The page inlines meshcat's viewer JavaScript (about 0.9 MB) and the scene; it loads
    nothing from the network. A short-lived local meshcat server builds it and is stopped
    before returning.

    Args:
        system: The robot (from :func:`shapeplan.load`); its URDF gives the visual geometry.
        record: A :class:`~shapeplan.planning.shape_plan.ShapePlan` or a :class:`~shapeplan.loop.rollout.Rollout`
            of that robot. A rollout that ends in a non-finite state plays up to its last finite one.
        fps: Frames per second of the animation [1/s], in (0, ``MAX_FPS``]; frames are
            resampled from the record's time grid, one second of motion per second of playback.
        package_dirs: ``{package name: folder}`` for ``package://NAME/...`` mesh paths (the
            folder is the package's root); packages not given are looked up in
            ``ROS_PACKAGE_PATH`` (each entry a package or a folder of packages), in
            ``AMENT_PREFIX_PATH`` (``<prefix>/share/<package>``), then in the URDF's folder;
            ``model://NAME/...`` the same way. Meshes are read only from inside those folders
            and the URDF's folder: a mesh that is missing, unreadable, or lies outside them
            (``../..``, an absolute path elsewhere) is never opened and is drawn as the link's
            collision geometry (or the box of its inertia) with a :class:`~.robot_geometry.MeshWarning`.

    Returns:
        The HTML text.

    Raises:
        TypeError: ``system`` or ``record`` is not of the expected type.
        ValueError: The record is for another robot, is malformed, or ``fps`` is out of range.
        InputError: ``package_dirs`` is not a dict of package names to existing folders.
        ModelError: The model's URDF text cannot be parsed.

    Warns:
        MeshWarning: Once per mesh file that is not drawn, naming the link, the file and why.
    """
    scene = _playback(system, record, fps, package_dirs)  # validate and compute before starting a server
    meshcat = _meshcat()
    viewer = _start_viewer(meshcat)
    try:
        _load(viewer, scene)
        return viewer.static_html()
    finally:
        _stop_viewer(viewer)


def write_html(system: System, record: ShapePlan | Rollout, path: str | os.PathLike, *, fps: float = 30,
               package_dirs: dict | None = None) -> Path:
    """Write :func:`playback_html` to ``path`` (overwriting it); returns the path written.

    Args:
        system, record, fps, package_dirs: As for :func:`playback_html`.
        path: Output file (``.html``); its folder must exist.
    """
    html = playback_html(system, record, fps=fps, package_dirs=package_dirs)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)  # every output creates its folder (README, "Outputs")
    path.write_text(html, encoding="utf-8")
    return path


class _Stop(Exception):
    """Raised in the main thread by SIGTERM while :func:`serve` blocks."""


def serve(system: System, record: ShapePlan | Rollout, *, fps: float = 30, open_browser: bool = False,
          package_dirs: dict | None = None) -> None:
    """Play ``record`` in a live meshcat viewer on 127.0.0.1 until Ctrl-C (or SIGTERM).

    Starts meshcat's local server, loads the scene, prints the viewer's URL on stderr (so that
    stdout stays clean for ``--json``), and blocks. On Ctrl-C or SIGTERM it returns normally;
    in every case the server process is killed and waited for before returning. (Called from
    a thread other than the main one it cannot see Ctrl-C and blocks until the process ends;
    meshcat's exit hook then stops the server.)

    Args:
        system, record, fps, package_dirs: As for :func:`playback_html`.
        open_browser: Also open the URL in the default web browser.

    Raises:
        TypeError, ValueError, InputError, ModelError: As for :func:`playback_html`, before any
            server is started (and the same :class:`~.robot_geometry.MeshWarning`).
    """
    scene = _playback(system, record, fps, package_dirs)
    meshcat = _meshcat()
    in_main = threading.current_thread() is threading.main_thread()
    previous = signal.getsignal(signal.SIGTERM) if in_main else None

    def stop(signum, frame):
        raise _Stop

    viewer = None
    try:
        if in_main:  # SIGTERM would otherwise end Python without running the finally below
            signal.signal(signal.SIGTERM, stop)
        viewer = _start_viewer(meshcat)
        _load(viewer, scene)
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
