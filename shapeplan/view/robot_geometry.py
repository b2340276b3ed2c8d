"""The robot's visual geometry, read from its URDF as data: shapes, materials, meshes and stand-ins.

Every ``<visual>`` of a link becomes a :class:`_Drawable` named ``<link>_<k>`` (Pinocchio's
names), read from the URDF text the model was built from (``System.urdf_xml``). Boxes,
spheres and cylinders are kept as such; STL, OBJ and DAE meshes (relative paths,
``package://``) are loaded with trimesh as triangles. Meshes are read only from the URDF's
folder and the package folders (``package_dirs``, ``ROS_PACKAGE_PATH``,
``AMENT_PREFIX_PATH``); any other is drawn as its link's collision geometry (or the box of
its inertia), with a :class:`MeshWarning`. trimesh and yourdfpy are imported only when a
URDF has meshes. Nothing here knows meshcat.
"""

from __future__ import annotations

import io
import math
import os
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import InputError, ModelError
from ..model.system import System

__all__ = ["MeshWarning"]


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
