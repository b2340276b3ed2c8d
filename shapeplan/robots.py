"""The bundled robots: a registry of names to URDF files.

In a checkout the robots live in ``<repo>/robots/<name>/<name>.urdf``; in an installed
wheel the same folder is shipped as ``shapeplan/_robots``.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["robots_dir", "bundled_robots", "bundled_urdf"]


def robots_dir() -> Path:
    """Folder holding the bundled robots (wheel layout first, then checkout layout)."""
    here = Path(__file__).resolve().parent
    for candidate in (here / "_robots", here.parent / "robots"):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(
        f"bundled robots not found next to {here}: reinstall shapeplan (pip install shapeplan)"
    )


def bundled_robots() -> list[str]:
    """Names of the bundled robots, sorted."""
    root = robots_dir()
    return sorted(p.name for p in root.iterdir() if (p / f"{p.name}.urdf").is_file())


def bundled_urdf(name: str) -> Path | None:
    """URDF path of bundled robot ``name``, or ``None`` if there is no such robot."""
    path = robots_dir() / name / f"{name}.urdf"
    return path if path.is_file() else None
