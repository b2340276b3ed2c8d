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
  its link's collision primitive, with a :class:`MeshWarning`;
* the desired output path drawn on the floor (``paths/desired``, at ``DESIRED_Z``), and the
  planned output of a plan (``paths/planned``) or the simulated output of a rollout
  (``paths/simulated``), at ``TRACE_Z``;
* meshcat's floor grid, and a camera placed to frame the whole motion.

A ball that rolls on the floor (a ballbot's) turns as rolling without slip turns it, about
``ẑ × v``: joint angles cannot hold that orientation, since rolling is not integrable.

meshcat (a dependency of shapeplan), and trimesh and yourdfpy (for meshes) are imported
only when a function here is called, so ``import shapeplan.view.visualize`` costs nothing.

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
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import InputError, ModelError
from ..loop.rollout import Rollout
from ..model.system import System
from ..planning.shape_plan import ShapePlan

__all__ = ["playback_html", "write_html", "serve", "MeshWarning", "DESIRED_Z", "TRACE_Z", "MAX_FPS"]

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
        drawables: The robot's shapes, (G,) :class:`_Drawable`.
        placements: World placement of each shape at each frame, (F, G, 4, 4).
        paths: Node name -> (points (K, 3) in [m], colour).
        centre: World point the camera orbits [m], (3,).
        camera: Camera position relative to ``centre`` in meshcat's Y-up camera frame [m], (3,).
        fps: Frames per second of the animation [1/s].
    """

    root: str
    t: np.ndarray
    drawables: tuple
    placements: np.ndarray
    paths: dict
    centre: np.ndarray
    camera: np.ndarray
    fps: float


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


def _record_arrays(system, record, fps) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Validate the inputs; return ``t`` (N,), ``q`` (N, n), ``y_desired`` and the trace (N, p)."""
    if not isinstance(system, System):
        raise TypeError(f"system must be a shapeplan System (from shapeplan.load), got {type(system).__name__}")
    if not isinstance(record, (ShapePlan, Rollout)):
        raise TypeError(
            "record must be a ShapePlan (from shapeplan.planning.planner.plan) or a Rollout "
            f"(from shapeplan.loop.simulation.simulate), got {type(record).__name__}"
        )
    kind = type(record).__name__
    if record.robot != system.name:
        raise ValueError(f"the {kind} is for robot {record.robot!r}, not {system.name!r}")
    if isinstance(fps, bool) or not isinstance(fps, (int, float)) or not (0 < fps <= MAX_FPS):
        raise ValueError(f"fps must be a number of frames per second in (0, {MAX_FPS:g}], got {fps!r}")
    if system.path is None and not system.urdf_xml:
        raise ValueError(f"{system.name} has no URDF text or file to read its visual geometry from")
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


# --------------------------------------------------------------------------- the robot's visual geometry
class MeshWarning(UserWarning):
    """A mesh of the URDF's visual geometry was not drawn; a primitive stands in for it.

    Issued (once per mesh file and reason) when the mesh is missing, has an absolute path or
    one that leads outside the URDF's folder and the package folders (such files are never
    opened), names an unknown package, or cannot be read as a triangle mesh.
    """


@dataclass(frozen=True)
class _Shape:
    """One drawable geometry in its own frame, as data (no meshcat object yet).

    Attributes:
        kind: ``"box"``, ``"sphere"``, ``"cylinder"`` (axis z, as in URDF) or ``"mesh"``.
        size: Box edge lengths (3,), sphere ``(radius,)`` or cylinder ``(radius, length)`` [m];
            empty for a mesh.
        vertices: Mesh vertices (V, 3) [m], scaled; ``None`` for primitives.
        faces: Mesh triangles (T, 3), indices into ``vertices``; ``None`` for primitives.
    """

    kind: str
    size: tuple = ()
    vertices: np.ndarray | None = None
    faces: np.ndarray | None = None

    def bounds(self) -> tuple[np.ndarray, float]:
        """Centre (3,) [m] and radius [m] of a ball that holds the shape, in its own frame."""
        if self.kind == "mesh":
            lo, hi = self.vertices.min(axis=0), self.vertices.max(axis=0)
            return 0.5 * (lo + hi), 0.5 * float(np.linalg.norm(hi - lo))
        if self.kind == "box":
            return np.zeros(3), 0.5 * float(np.linalg.norm(self.size))
        if self.kind == "sphere":
            return np.zeros(3), float(self.size[0])
        return np.zeros(3), float(math.hypot(self.size[0], 0.5 * self.size[1]))


@dataclass(frozen=True)
class _Drawable:
    """A shape fixed to a link: what the viewer draws and animates at ``<root>/visuals/<name>``.

    Attributes:
        name: Node name, ``<link>_<k>`` for the k-th ``<visual>`` of the link (Pinocchio's
            naming); a stand-in for a mesh that was not drawn keeps the name of the visual it
            replaces (``<link>_<k>_<j>`` for its further pieces).
        link: The URDF link.
        frame: Pinocchio frame of the link.
        local: Placement of the shape in the link frame, (4, 4).
        shape: The geometry (:class:`_Shape`).
        color: RGB as ``0xRRGGBB``.
        opacity: In [0, 1].
    """

    name: str
    link: str
    frame: int
    local: np.ndarray
    shape: _Shape
    color: int = 0xBFBFBF
    opacity: float = 1.0


_MESH_SUFFIXES = (".stl", ".obj", ".dae", ".ply", ".off", ".glb")  # what trimesh reads from bytes alone
_STAND_IN_EDGE = (0.01, 2.0)  # [m]: smallest and largest edge of a link's stand-in box


def _tag(element) -> str:
    return element.tag.rsplit("}", 1)[-1]  # Drake writes a default namespace


def _child(element, tag: str):
    return next((c for c in element if _tag(c) == tag), None)


def _children(element, tag: str) -> list:
    return [c for c in element if _tag(c) == tag]


def _numbers(text, count: int, what: str) -> np.ndarray:
    values = np.array([float(v) for v in str(text).split()], dtype=float)
    if values.size == 1 and count == 3 and what == "scale":
        values = np.repeat(values, 3)  # a few files write one scale for all three axes
    if values.size != count or not np.all(np.isfinite(values)):
        raise ValueError(f"{what} '{text}' is not {count} finite number(s)")
    return values


def _origin(element) -> np.ndarray:
    """A ``<visual>``/``<collision>``/``<inertial>``'s ``<origin xyz rpy>`` as (4, 4)."""
    origin = _child(element, "origin")
    out = np.eye(4)
    if origin is not None:
        out[:3, :3] = pin.rpy.rpyToMatrix(*_numbers(origin.get("rpy", "0 0 0"), 3, "rpy"))
        out[:3, 3] = _numbers(origin.get("xyz", "0 0 0"), 3, "xyz")
    return out


def _rgba(material, named: dict) -> tuple[int, float] | None:
    """``<material>`` (inline ``<color>``, or the name of one defined elsewhere) -> (0xRRGGBB, opacity)."""
    if material is None:
        return None
    color = _child(material, "color")
    if color is not None and color.get("rgba"):
        try:
            rgba = np.clip(_numbers(color.get("rgba"), 4, "rgba"), 0.0, 1.0)
        except ValueError:
            return None
        r, g, b = (int(round(255 * c)) for c in rgba[:3])
        return (r << 16) | (g << 8) | b, float(rgba[3])
    return named.get(material.get("name"))


class _MeshSource:
    """Where a URDF's mesh files may be read from, and the reading itself.

    Readable files lie inside the URDF's folder or a package folder (from ``package_dirs``,
    ``ROS_PACKAGE_PATH`` or ``AMENT_PREFIX_PATH``), after resolving symbolic links; nothing
    else is ever opened.
    """

    def __init__(self, urdf: Path | None, package_dirs: dict[str, Path]):
        self.folder = urdf.parent.resolve() if urdf is not None else None
        self.packages = {name: folder.resolve() for name, folder in package_dirs.items()}
        # ROS 1: each ROS_PACKAGE_PATH entry is a package or a folder of packages; ROS 2: <prefix>/share/<package>
        self.ros_path = [Path(e).expanduser().resolve() for e in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep)
                         if e]
        self.ros_path += [Path(e).expanduser().resolve() / "share"
                          for e in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if e]
        self.roots = [*self.packages.values(), *self.ros_path] + ([self.folder] if self.folder else [])
        self._cache: dict[str, tuple] = {}

    def package(self, name: str) -> Path | None:
        """The folder of package ``name``: ``package_dirs``, then ``ROS_PACKAGE_PATH``, then ``AMENT_PREFIX_PATH``."""
        if name in self.packages:
            return self.packages[name]
        for entry in self.ros_path:
            for folder in ((entry,) if entry.name == name else ()) + (entry / name,):
                if folder.is_dir():
                    folder = folder.resolve()  # a linked package (colcon --symlink-install) is read where it is
                    self.packages[name] = folder
                    self.roots.append(folder)
                    return folder
        return None

    def _inside(self, path: Path) -> bool:
        return any(path == root or root in path.parents for root in self.roots)

    def resolve(self, filename: str) -> tuple[Path | None, str]:
        """``filename`` of a ``<mesh>`` -> (a readable file, "") or (None, the reason it is not read)."""
        import yourdfpy  # its filename handlers for relative paths and file:// URIs

        scheme = next((s for s in ("package://", "model://") if filename.startswith(s)), None)
        if scheme is not None:  # Gazebo's model://NAME/... is looked up as a package
            package, _, rest = filename[len(scheme):].partition("/")
            folder = self.package(package)
            hint = ""
            if folder is None:
                if self.folder is None:
                    return None, f"package '{package}' is unknown: pass --package-dir {package}=DIR"
                folder = self.folder  # the URDF at its package's root, beside meshes/
                guess = next((str(a) for a in self.folder.parents if a.name == package), "DIR")
                hint = (f"; pass --package-dir {package}={guess} (package_dirs={{'{package}': ...}}) "
                        "or add the package's parent folder to ROS_PACKAGE_PATH")
            candidate = folder / rest  # a '..' in rest is caught below, once resolved
        elif "://" in filename and not filename.startswith("file://"):
            return None, f"the scheme '{filename.split('://')[0]}://' is not supported; use a relative path or package://"
        else:
            path = yourdfpy.filename_handler_ignore_directive(filename)  # file:///a/b -> /a/b
            if os.path.isabs(path):
                candidate = Path(path)
                if not self._inside(candidate.resolve()):
                    return None, ("it is an absolute path outside the URDF's folder and the package folders; "
                                  "not read (make it relative to the URDF, or package://)")
            elif self.folder is None:
                return None, "the model has no URDF file to resolve a relative path against"
            else:
                candidate = Path(yourdfpy.filename_handler_relative(path, str(self.folder)))
            hint = ""
        if not filename:
            return None, "it has no filename"
        resolved = candidate.resolve()
        if not self._inside(resolved):
            return None, "it resolves outside the URDF's folder and the package folders; not read"
        if not resolved.is_file():
            return None, f"not found (looked for {resolved}){hint}"
        if resolved.suffix.lower() not in _MESH_SUFFIXES:
            return None, (f"the format '{resolved.suffix}' is not supported; supported: "
                          + ", ".join(_MESH_SUFFIXES))
        return resolved, ""

    def load(self, filename: str, scale: np.ndarray) -> tuple[_Shape | None, str]:
        """The mesh of ``filename``, scaled by ``scale`` (3,), or (None, the reason it is not drawn)."""
        key = filename
        if key not in self._cache:
            self._cache[key] = self._read(filename)
        mesh, reason = self._cache[key]
        if mesh is None:
            return None, reason
        vertices, faces = mesh
        return _Shape("mesh", vertices=vertices * scale, faces=faces), ""

    def _read(self, filename: str):
        path, reason = self.resolve(filename)
        if path is None:
            return None, reason
        import trimesh  # a declared dependency; imported only when a URDF has meshes

        data = path.read_bytes()  # the one read: no resolver, so no .mtl or texture is followed
        kind = path.suffix.lower()[1:]
        try:
            mesh = trimesh.load(io.BytesIO(data), file_type=kind, force="mesh")
        except Exception as exc:  # trimesh and its loaders raise anything on a broken file
            return None, f"{path} cannot be read as a mesh ({type(exc).__name__}: {exc})"
        vertices = np.asarray(getattr(mesh, "vertices", np.zeros((0, 3))), dtype=float)
        faces = np.asarray(getattr(mesh, "faces", np.zeros((0, 3))), dtype=np.int64)
        if faces.ndim != 2 or faces.shape[0] == 0 or not np.all(np.isfinite(vertices)):
            return None, f"{path} holds no triangles"
        if kind == "dae":
            vertices = vertices * _collada_unit(data)
        return (vertices, faces), ""


def _collada_unit(data: bytes) -> float:
    """``<unit meter="...">`` of a COLLADA file [m per unit] (1 when absent), as RViz applies it."""
    import re

    match = re.search(rb"<unit\b[^>]*\bmeter\s*=\s*[\"']([^\"']+)[\"']", data[:65536])
    try:
        unit = float(match.group(1)) if match else 1.0
    except ValueError:
        return 1.0
    return unit if math.isfinite(unit) and unit > 0 else 1.0


def _primitive(geometry) -> _Shape | None:
    """A ``<geometry>`` box, sphere or cylinder as a :class:`_Shape` (``None`` for anything else)."""
    box, sphere, cylinder = (_child(geometry, t) for t in ("box", "sphere", "cylinder"))
    if box is not None:
        return _Shape("box", tuple(_numbers(box.get("size"), 3, "box size")))
    if sphere is not None:
        return _Shape("sphere", tuple(_numbers(sphere.get("radius"), 1, "sphere radius")))
    if cylinder is not None:
        return _Shape("cylinder", (float(_numbers(cylinder.get("radius"), 1, "cylinder radius")[0]),
                                   float(_numbers(cylinder.get("length"), 1, "cylinder length")[0])))
    return None


def _stand_ins(link, source: "_MeshSource") -> list[tuple[np.ndarray, _Shape, str]]:
    """What to draw for a link whose visual is not drawn: its collision geometry, or a box.

    The collision geometry is its primitives and those of its meshes that can be read. The
    box has the edge lengths of the uniform box with the link's mass and principal moments
    of inertia (clipped to ``_STAND_IN_EDGE``), at its centre of mass.
    """
    out = []
    for collision in _children(link, "collision"):
        geometry = _child(collision, "geometry")
        mesh = _child(geometry, "mesh") if geometry is not None else None
        try:
            if mesh is not None:
                shape, _ = source.load(mesh.get("filename") or "", _numbers(mesh.get("scale", "1 1 1"), 3, "scale"))
            else:
                shape = _primitive(geometry) if geometry is not None else None
            if shape is not None:
                out.append((_origin(collision), shape, f"its collision {shape.kind}"))
        except ValueError:
            continue
    if out:
        return out
    local, edges = np.eye(4), np.full(3, _STAND_IN_EDGE[0])
    inertial = _child(link, "inertial")
    try:
        if inertial is not None:
            local = _origin(inertial)
            mass = float(_child(inertial, "mass").get("value"))
            el = _child(inertial, "inertia")
            I = np.array([[float(el.get(a, 0)) for a in row] for row in
                          (("ixx", "ixy", "ixz"), ("ixy", "iyy", "iyz"), ("ixz", "iyz", "izz"))])
            moments, axes = np.linalg.eigh(I)
            squares = 6.0 / mass * (moments.sum() - 2.0 * moments)  # box: I_k = m (a_i² + a_j²) / 12
            if mass > 0 and np.all(np.isfinite(squares)):
                edges = np.sqrt(np.clip(squares, _STAND_IN_EDGE[0] ** 2, None))
                local = local @ np.block([[axes * np.sign(np.linalg.det(axes)), np.zeros((3, 1))],
                                          [np.zeros((1, 3)), np.ones((1, 1))]])
    except (AttributeError, TypeError, ValueError, np.linalg.LinAlgError):
        local, edges = np.eye(4), np.full(3, _STAND_IN_EDGE[0])
    return [(local, _Shape("box", tuple(np.clip(edges, *_STAND_IN_EDGE))), "the box of its inertia")]


def _drawables(system: System, package_dirs: dict[str, Path]) -> list[_Drawable]:
    """Every visual of the model's URDF text as a :class:`_Drawable`; meshes loaded, or stood in for.

    The URDF text is the one the Pinocchio model was built from (``system.urdf_xml``), so that
    links and frames match it even when the loader rewrote the file; relative mesh paths and
    ``package://`` resolve against the folder of the user's file (``system.path``). A file
    without any ``<visual>`` is drawn by its ``<collision>`` elements instead.
    """
    import xml.etree.ElementTree as ET

    text = system.urdf_xml or (system.path.read_text(encoding="utf-8") if system.path is not None else "")
    try:
        robot = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ModelError(f"cannot read the visual geometry: {exc}", path=system.path) from None
    named = {}  # a named material may be defined at the top or in any visual, and used anywhere
    for material in (e for e in robot.iter() if _tag(e) == "material"):
        rgba = _rgba(material, {})
        if rgba is not None and material.get("name"):
            named.setdefault(material.get("name"), rgba)
    model, source, out, told = system.model, _MeshSource(system.path, package_dirs), [], set()
    # a file with no <visual> at all (some publish collisions only) is drawn by its collisions
    drawn_as = "visual" if any(_children(link, "visual") for link in _children(robot, "link")) else "collision"
    where = f"{system.path}: " if system.path is not None else ""
    names: set[str] = set()

    def unique(node: str) -> str:
        node = node.replace("/", "_")  # a '/' would nest meshcat nodes
        while node in names:
            node += "_"
        names.add(node)
        return node

    for link in _children(robot, "link"):
        name = link.get("name")
        if not model.existFrame(name):
            continue  # a link the loader removed (nothing of the model moves it)
        frame = model.getFrameId(name, pin.BODY) if model.existFrame(name, pin.BODY) else model.getFrameId(name)
        stood_in = False
        for k, visual in enumerate(_children(link, drawn_as)):
            color, opacity = _rgba(_child(visual, "material"), named) or (0xBFBFBF, 1.0)
            geometry = _child(visual, "geometry")
            mesh = _child(geometry, "mesh") if geometry is not None else None
            try:
                local = _origin(visual)
                shape = _primitive(geometry) if geometry is not None else None
                if mesh is not None:
                    filename = mesh.get("filename") or ""
                    shape, reason = source.load(filename, _numbers(mesh.get("scale", "1 1 1"), 3, "scale"))
                    what = f"mesh '{filename}'"
                else:
                    reason, what = "it is not a box, sphere, cylinder or mesh", "geometry"
            except ValueError as exc:
                shape, reason, what = None, str(exc), "geometry"
            if shape is not None:
                out.append(_Drawable(unique(f"{name}_{k}"), name, frame, local, shape, color, opacity))
                continue
            if stood_in:
                drawn = "not drawn (the link's stand-in is drawn once)"
            else:
                stand_ins = _stand_ins(link, source)
                for j, (placement, stand_in, _) in enumerate(stand_ins):
                    out.append(_Drawable(unique(f"{name}_{k}" + (f"_{j}" if j else "")), name, frame, placement,
                                         stand_in, color, opacity))
                drawn, stood_in = "drawn as " + " and ".join(d for _, _, d in stand_ins), True
            message = f"{where}link '{name}': visual {what}: {reason}; {drawn}"
            if (what, reason) not in told:
                told.add((what, reason))
                warnings.warn(message, MeshWarning, stacklevel=2)
    return out


def _package_dirs(package_dirs) -> dict[str, Path]:
    """Validate ``package_dirs`` ({package name: folder}) before any work."""
    if package_dirs is None:
        return {}
    if not isinstance(package_dirs, Mapping):
        raise InputError(f"package_dirs must be a dict {{package name: folder}}, got {type(package_dirs).__name__}",
                         option="package_dirs")
    out = {}
    for name, folder in package_dirs.items():
        if not isinstance(name, str) or not name or "/" in name or name in (".", ".."):
            raise InputError(f"package_dirs: {name!r} is not a package name (package://NAME/...)",
                             option="package_dirs")
        path = Path(folder).expanduser()
        if not path.is_dir():
            raise InputError(f"package_dirs: the folder of package '{name}', {str(folder)!r}, is not a directory",
                             option="package_dirs")
        out[name] = path
    return out


def _frames(system: System, t: np.ndarray, q: np.ndarray, fps: float) -> tuple[np.ndarray, np.ndarray]:
    """Frame times [s] (F,) at ``fps`` over the record, and configurations (F, nq).

    The record's coordinates are interpolated linearly, then mapped to Pinocchio's
    configurations by the System (so continuous joints stay on their circle).
    """
    n_frames = int(math.floor((t[-1] - t[0]) * fps + 1e-9)) + 1
    tf = t[0] + np.arange(n_frames) / fps
    qf = np.column_stack([np.interp(tf, t, q[:, k]) for k in range(q.shape[1])])
    return tf, system.to_configuration(qf)


def _joint_placements(model: pin.Model, configurations: np.ndarray) -> np.ndarray:
    """World placement of every joint at every configuration, (F, njoints, 4, 4)."""
    data = model.createData()
    out = np.empty((configurations.shape[0], model.njoints, 4, 4))
    for i, qf in enumerate(configurations):
        pin.forwardKinematics(model, data, qf)
        for j in range(model.njoints):
            out[i, j] = data.oMi[j].homogeneous
    return out


@dataclass(frozen=True)
class _Rolling:
    """A ball that rolls on the floor without slipping: the joint that carries it and its radius [m]."""

    joint: int
    radius: float


def _rolling_ball(system: System) -> _Rolling | None:
    """The joint of a ball whose angular velocity is the no-slip rolling ``ω = ẑ × v / r``, if any.

    A model can only hold the ball's orientation as joint angles (the bundled ballbot: a
    rotation about y by x/r, then about x by -y/r), which is right at the origin and turns
    about the wrong axes away from it: rolling is not integrable. The ball is recognised by
    its angular velocity at the origin, ``ẑ × v / r`` with ``v`` the output velocity (two
    ground-plane components), and its displayed orientation is then integrated from the
    rolling itself (:func:`_roll`).
    """
    if len(system.output_axes) != 2:
        return None  # a planar robot's wheel turns about one fixed axis: its joint angle is exact
    model, data = system.model, system.model.createData()
    pin.computeJointJacobians(model, data, system.to_configuration(np.zeros(system.n))[0])
    C = system.C
    target = np.vstack([-C[1], C[0], np.zeros(system.n)])  # ẑ × (v_x, v_y, 0) per unit radius
    scale = float(np.sum(target * target))
    found = None
    for j in range(1, model.njoints):
        W = pin.getJointJacobian(model, data, j, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[3:] @ system.P
        k = float(np.sum(W * target)) / scale  # 1 / r
        if k > 0 and np.linalg.norm(W - k * target) <= 1e-9 * k * math.sqrt(scale):
            found = _Rolling(j, 1.0 / k)
    return found


def _roll(system: System, rolling: _Rolling, t: np.ndarray, q: np.ndarray, tf: np.ndarray,
          joints: np.ndarray) -> None:
    """Replace the ball joint's orientation in ``joints`` (F, njoints, 4, 4) by the rolled one.

    From the record's first sample, each step of the centre ``Δc`` turns the ball by
    ``exp(ẑ × Δc / r)`` (no slip, no spin about the vertical), exact for a centre moving on
    straight segments between samples; a frame between two samples turns on from the earlier.
    """
    model, data, j, r = system.model, system.model.createData(), rolling.joint, rolling.radius
    centres = np.empty((t.size, 3))
    for i, qi in enumerate(system.to_configuration(q)):
        pin.forwardKinematics(model, data, qi)
        centres[i] = data.oMi[j].translation
        if i == 0:
            start = data.oMi[j].rotation.copy()
    up = np.array([0.0, 0.0, 1.0])
    R = np.empty((t.size, 3, 3))
    R[0] = start
    for i in range(1, t.size):
        R[i] = pin.exp3(np.cross(up, centres[i] - centres[i - 1]) / r) @ R[i - 1]
    before = np.clip(np.searchsorted(t, tf, side="right") - 1, 0, t.size - 1)
    for f, i in enumerate(before):
        joints[f, j, :3, :3] = pin.exp3(np.cross(up, joints[f, j, :3, 3] - centres[i]) / r) @ R[i]


def _placements(system: System, drawables: list, joints: np.ndarray) -> np.ndarray:
    """World placement of every drawable at every frame, (F, G, 4, 4), from the joints' (F, njoints, 4, 4)."""
    out = np.empty((joints.shape[0], len(drawables), 4, 4))
    for g, d in enumerate(drawables):
        frame = system.model.frames[d.frame]
        out[:, g] = joints[:, frame.parentJoint] @ (frame.placement.homogeneous @ d.local)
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


def _extent(drawables: list, placements: np.ndarray) -> np.ndarray:
    """Points (F*G*2, 3) [m] bounding the space the robot sweeps (centre of each shape ± its radius)."""
    points = []
    for g, d in enumerate(drawables):
        centre, radius = d.shape.bounds()
        c = placements[:, g, :3, :3] @ centre + placements[:, g, :3, 3]
        points += [c - radius, c + radius]
    return np.concatenate(points) if points else np.zeros((0, 3))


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


def _playback(system, record, fps, package_dirs) -> _Playback:
    t, q, y_desired, trace = _record_arrays(system, record, fps)
    drawables = _drawables(system, _package_dirs(package_dirs))
    tf, configurations = _frames(system, t, q, fps)
    joints = _joint_placements(system.model, configurations)
    rolling = _rolling_ball(system)
    if rolling is not None:
        _roll(system, rolling, t, q, tf, joints)
    placements = _placements(system, drawables, joints)
    data = system.model.createData()
    pin.framesForwardKinematics(system.model, data, configurations[0])
    off_axis = data.oMf[system.model.getFrameId(system.output_link)].translation
    trace_name = "planned" if isinstance(record, ShapePlan) else "simulated"
    paths = {
        "desired": (_on_floor(system, y_desired, off_axis, DESIRED_Z), _DESIRED_COLOR),
        trace_name: (_on_floor(system, trace, off_axis, TRACE_Z), _TRACE_COLOR),
    }
    centre, camera = _camera(np.concatenate([_extent(drawables, placements), *(pts for pts, _ in paths.values())]))
    root = system.name.replace("/", "_") or "robot"
    return _Playback(root=root, t=tf, drawables=tuple(drawables), placements=placements, paths=paths,
                     centre=centre, camera=camera, fps=float(fps))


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
            collision geometry (or the box of its inertia) with a :class:`MeshWarning`.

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
            server is started (and the same :class:`MeshWarning`).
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
