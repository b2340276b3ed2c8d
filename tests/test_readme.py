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


def test_readme_python_example_runs(tmp_path, monkeypatch):
    import re
    import warnings

    readme = (ROOT / "README.md").read_text()
    example = re.search(r"## Python\n\n```python\n(.*?)```", readme, re.S).group(1)
    monkeypatch.chdir(tmp_path)  # it writes figure8.npz and waypoints.html
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the figure-8 starts moving: InitialStateWarning by design
        namespace: dict = {}
        exec(compile(example, "README.md", "exec"), namespace)
    assert namespace["p"].rmse_m < 1e-5
    assert namespace["r"].balanced and namespace["r"].final_error_m < 1e-3
    assert (tmp_path / "figure8.npz").is_file() and (tmp_path / "waypoints.html").is_file()


def test_readme_own_loop_example_runs_on_the_public_api_and_tracks():
    import re
    import warnings

    readme = (ROOT / "README.md").read_text()
    example = re.search(r"### In your own loop\n.*?```python\n(.*?)```", readme, re.S).group(1)
    assert "shapeplan." in example and "._" not in example  # nothing private
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        namespace: dict = {}
        exec(compile(example, "README.md", "exec"), namespace)
    system, q, plan, t = namespace["system"], namespace["q"], namespace["plan"], namespace["t"]
    error = abs(system.C @ q + system.y0 - plan.sample([t + 0.002])["y"][0]).max()
    assert error < 1e-9  # the project's own plant from the planned state: exact tracking
    assert set(namespace["efforts"]) == {"wheel", "lean"}
    assert namespace["efforts"]["wheel"] == -namespace["efforts"]["lean"]
