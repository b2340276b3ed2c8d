"""Shared paths and fixtures of the test suite.

* ``REPO``, ``ROBOTS``, ``FIXTURES``: the checkout, its bundled robots and the test URDFs.
* :func:`bundled_system`: a bundled robot's System, loaded once per test session (Systems are
  not modified by the library: perturbed copies are new objects). The fixture
  ``bundled`` hands the same loader to tests that prefer fixtures.
* :func:`variant_file`: a fixture file with a few exact edits, written into a temporary folder.
* ``write_urdf``: writes URDF text (and optionally its sidecar) into the test's temporary folder.
* :func:`run_cli`: ``shapeplan ARGS`` in-process (``shapeplan.cli.main``), its exit code and
  output as a finished process's (a subprocess costs a second of imports per call).
* ``ERD_ROBOTS``, ``ERD_URDFS``: example-robot-data's robots folder and every URDF in it, found
  through the package itself (:func:`shapeplan.model.robots.erd_robots_dir`); it is a required
  dependency, so ``tests/test_erd_data.py`` fails when it is missing instead of skipping.
* ``docs_site``: the documentation built once per session (executing every tutorial), the
  README's command with another output folder: ``python -m sphinx -W --keep-going -b html docs <out>``.
"""

from __future__ import annotations

import functools
import os
import subprocess
import sys
from pathlib import Path

import pytest

import shapeplan

from shapeplan.model.robots import erd_robots_dir

REPO = Path(__file__).resolve().parents[1]
ERD_ROBOTS = erd_robots_dir()
ERD_URDFS = sorted(ERD_ROBOTS.rglob("*.urdf")) if ERD_ROBOTS is not None else []
ROBOTS = REPO / "robots"
FIXTURES = Path(__file__).resolve().parent / "fixtures"
DOCS = REPO / "docs"
#: Time limit of the docs build [s]; it takes ~90 s on 2 idle cores.
DOCS_BUILD_TIMEOUT = 900


def variant_file(tmp_path: Path, source: Path, *edits: tuple[str, str], name: str | None = None,
                 sidecar: str | None = None) -> Path:
    """``source`` with each ``(old, new)`` applied once (``old`` must be there), written into ``tmp_path``.

    ``sidecar``: text of a ``.shapeplan.toml`` written beside it. Returns the new file's path.
    """
    text = source.read_text()
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new, 1)
    path = tmp_path / (name or source.name)
    path.write_text(text)
    if sidecar is not None:
        path.with_name(path.name[: -len(".urdf")] + ".shapeplan.toml").write_text(sidecar)
    return path


@functools.lru_cache(maxsize=None)
def bundled_system(name: str) -> shapeplan.System:
    """The bundled robot ``name``, loaded once per session."""
    return shapeplan.load(name)


@pytest.fixture(scope="session")
def bundled():
    """``bundled(name)`` -> the session's System of bundled robot ``name``."""
    return bundled_system


def run_cli(*argv: str) -> "subprocess.CompletedProcess":
    """``shapeplan ARGV`` run in-process; ``returncode``, ``stdout`` and ``stderr`` as a process's."""
    import contextlib
    import io
    import subprocess

    from shapeplan.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(argv))
    return subprocess.CompletedProcess(["shapeplan", *argv], code, out.getvalue(), err.getvalue())


@pytest.fixture
def write_urdf(tmp_path):
    """``write_urdf(text, name="robot.urdf", sidecar=None)`` -> path of the URDF written in ``tmp_path``."""

    def write(text: str, name: str = "robot.urdf", sidecar: str | None = None) -> Path:
        path = tmp_path / name
        path.write_text(text, encoding="utf-8")
        if sidecar is not None:
            path.with_name(path.stem + ".shapeplan.toml").write_text(sidecar, encoding="utf-8")
        return path

    return write


@pytest.fixture(scope="session")
def docs_site(tmp_path_factory) -> Path:
    """The built documentation site (HTML), once per session; the build fails the test on any warning."""
    out = tmp_path_factory.mktemp("docs_html")
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}  # Agg would drop the figures
    result = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-b", "html", str(DOCS), str(out)],
        capture_output=True, text=True, timeout=DOCS_BUILD_TIMEOUT, env=env, cwd=REPO,
    )
    assert result.returncode == 0, (
        f"the docs build failed (exit {result.returncode}):\n{result.stderr[-8000:]}\n--- stdout ---\n{result.stdout[-4000:]}"
    )
    return out
