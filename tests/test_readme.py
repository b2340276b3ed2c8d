"""The README shows generated results only: its benchmark sections equal the generated files."""

from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _update_readme():
    spec = importlib.util.spec_from_file_location("update_readme", ROOT / "benchmarks" / "update_readme.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_readme_sections_match_generated_tables():
    readme = (ROOT / "README.md").read_text()
    assert _update_readme().sync(readme) == readme, "run: python benchmarks/update_readme.py"


def test_readme_quick_start_is_what_ci_runs():
    readme = (ROOT / "README.md").read_text()
    ci = (ROOT / ".ci" / "run").read_text()
    commands = [line for line in readme.splitlines() if line.startswith(("python3 -m venv", ".venv/bin/pip"))]
    assert len(commands) == 2
    for command in commands:
        assert command in ci
