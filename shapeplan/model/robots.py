"""The robots known by name: a registry of names to URDF files.

Bundled robots: in a checkout they live in ``<repo>/robots/<name>/<name>.urdf``; in an
installed wheel the same folder is shipped as ``shapeplan/_robots``.

example-robot-data robots (``erd:NAME``, listed by ``shapeplan robots --erd``): every URDF
that package installs under ``site-packages/cmeel.prefix/share/example-robot-data/robots/``.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["robots_dir", "bundled_robots", "bundled_urdf", "erd_robots_dir", "erd_robots", "erd_urdf", "ERD_PREFIX"]


def robots_dir() -> Path:
    """Folder holding the bundled robots (wheel layout first, then checkout layout)."""
    here = Path(__file__).resolve().parents[1]  # the package: shapeplan/model/robots.py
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


# ------------------------------------------------------------------ example-robot-data

#: Where example-robot-data 6 installs its robots, relative to site-packages.
_ERD_SUBDIR = Path("cmeel.prefix/share/example-robot-data/robots")
#: Prefix of a target naming an example-robot-data robot, e.g. ``erd:solo12``.
ERD_PREFIX = "erd:"


def erd_robots_dir() -> Path | None:
    """The ``robots`` folder of the installed example-robot-data, or ``None`` if it is not installed."""
    from importlib import metadata

    try:
        candidate = Path(metadata.distribution("example-robot-data").locate_file(_ERD_SUBDIR))
    except metadata.PackageNotFoundError:
        return None
    return candidate if candidate.is_dir() else None


def erd_robots() -> dict[str, Path]:
    """Every example-robot-data URDF by name, sorted: the file's stem (``"solo12"``), or
    ``"<folder>/<stem>"`` (``"anymal_c_simple_description/anymal"``) for a stem shipped twice.

    Empty when example-robot-data is not installed.
    """
    root = erd_robots_dir()
    if root is None:
        return {}
    paths = sorted(root.glob("*/*/*.urdf"))
    stems = [p.stem for p in paths]
    named = {(p.stem if stems.count(p.stem) == 1 else f"{p.parent.parent.name}/{p.stem}"): p for p in paths}
    return dict(sorted(named.items()))


def erd_urdf(name: str) -> Path:
    """URDF path of example-robot-data robot ``name`` (see :func:`erd_robots`).

    ``"<folder>/<stem>"`` is accepted for every robot, unique stem or not.

    Raises:
        ModelError: example-robot-data is not installed, or there is no such robot (the
            message lists the closest names and how to list them all).
    """
    import difflib

    from ..errors import ModelError

    robots = erd_robots()
    if not robots:
        raise ModelError(f"'{ERD_PREFIX}{name}' names an example-robot-data robot, but example-robot-data is not "
                         "installed: pip install example-robot-data", path=None)
    if name in robots:
        return robots[name]
    qualified = {f"{p.parent.parent.name}/{p.stem}": p for p in robots.values()}
    if name in qualified:
        return qualified[name]
    same_stem = [n for n in robots if n.endswith(f"/{name}")]
    if same_stem:
        raise ModelError(f"example-robot-data ships '{name}' {len(same_stem)} times; name one: {', '.join(same_stem)}",
                         path=None)
    close = difflib.get_close_matches(name, list(robots), n=5, cutoff=0.5)
    hint = f"closest: {', '.join(close)}; " if close else ""
    raise ModelError(f"example-robot-data has no robot '{name}'; {hint}"
                     f"`shapeplan robots --erd` lists all {len(robots)}", path=None)
