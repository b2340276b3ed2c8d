"""The documentation site builds with warnings as errors, and its executed pages show real output.

One Sphinx build of ``docs/`` into a temporary folder per test session — myst-nb executes
every tutorial, so this is also the test that the tutorials run (about 90 s on 2 cores).
Select these tests with ``-k docs``. The build is the README's command with another output
folder: ``python -m sphinx -W --keep-going -b html docs <out>``.
"""

from __future__ import annotations

import html
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DOCS = REPO / "docs"
TUTORIALS = ("ballbot", "cartpole", "cartpole3d", "segway", "wheeled_pendulum")
BROWSER_TIMEOUT = 180  # [s] for one headless-Chromium check (it takes ~6 s)


@pytest.fixture(scope="module")
def site(docs_site) -> Path:
    """The session's docs build (conftest.py), shared with tests/test_docs_offline.py."""
    return docs_site


def article(page: Path) -> str:
    """The page's main content (furo's <article>), without the navigation around it."""
    assert page.is_file(), f"{page} was not built"
    text = page.read_text(encoding="utf-8")
    start, end = text.find("<article"), text.rfind("</article>")
    assert 0 <= start < end, f"{page} has no <article>"
    return text[start:end]


def text_of(fragment: str) -> str:
    return html.unescape(re.sub(r"<[^>]+>", "", fragment))


def output_images(site: Path, page: Path, content: str) -> list[Path]:
    """PNG files the page shows, resolved in the build (figures from executed cells or docs/figures)."""
    sources = re.findall(r'<img[^>]*\bsrc="([^"]+\.png)"', content)
    return [(page.parent / src).resolve() for src in sources]


def test_docs_build_with_warnings_as_errors(site):
    for page in ("index", "concepts", "paper_table", "api/index", *(f"tutorials/{t}" for t in TUTORIALS),
                 "tutorials/own_urdf"):
        assert (site / f"{page}.html").is_file(), page
    index = text_of(article(site / "index.html"))
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    for command in re.findall(r"```bash\n(.*?)\n```", readme, re.S)[:2]:  # the quick start, verbatim
        assert command in index, command


@pytest.mark.parametrize("robot", TUTORIALS)
def test_docs_tutorial_is_executed_with_figures_and_playback(site, robot):
    page = site / "tutorials" / f"{robot}.html"
    content = article(page)
    text = text_of(content)
    assert "all properties hold" in text  # the checker's own table, printed at build time
    assert "balanced throughout" in text  # the simulation ran
    assert "Traceback" not in text
    # warnings are printed as the CLI prints them, never raw with the build machine's file and line
    assert not re.search(r"\.py:\d+: \w+Warning", text)
    images = output_images(site, page, content)
    assert len(images) >= 2, "a plan figure and a rollout figure"
    assert all(p.is_file() and p.stat().st_size > 10_000 for p in images), images
    frames = re.findall(r'<iframe[^>]*\bsrc="([^"]+)"', content)
    assert frames == [f"../playback/{robot}.html"]
    target = (page.parent / frames[0]).resolve()
    assert target.is_file(), f"the playback iframe points at {target}, which is not in the build"
    playback = target.read_text(encoding="utf-8")
    assert "<title>MeshCat</title>" in playback and len(playback) > 500_000  # viewer inlined: plays offline


def test_docs_concepts_show_real_checker_output(site):
    text = text_of(article(site / "concepts.html"))
    assert "robot ballbot: external ball_x, ball_y; shape lean_y, lean_x" in text
    assert "all properties hold" in text
    assert "FAILS" in text and "1 property fail" in text  # the cart-pole actuated at the pole
    assert "paper (free)" in text and "Traceback" not in text


def test_docs_own_urdf_fails_then_passes_then_plans(site):
    page = site / "tutorials" / "own_urdf.html"
    content = article(page)
    text = text_of(content)
    assert "3 properties fail" in text  # the pybullet ballbot before its ball drive is named
    assert "joints that could be locked" in text  # the two-wheeler before its arms are locked
    assert text.count("all properties hold") >= 3 and "root: floating" in text and "default XML namespace" in text
    assert "SpecError" in text and "Traceback" not in text and "MeshWarning" not in text
    assert "[[actuator]]" in text  # the wheeled pendulum's sidecar, included from robots/
    assert output_images(site, page, content)
    frames = re.findall(r'<iframe[^>]*\bsrc="([^"]+)"', content)
    assert frames == [f"../playback/own_{name}.html" for name in ("pybullet_ballbot", "two_wheeler", "drake_cartpole")]
    for src in frames:  # each robot's playback is in the build and plays offline
        playback = (page.parent / src).resolve().read_text(encoding="utf-8")
        assert "<title>MeshCat</title>" in playback and len(playback) > 500_000


def test_docs_paper_table_is_included_with_its_figures(site):
    page = site / "paper_table.html"
    content = article(page)
    assert "<table" in content and "published (paper, MATLAB)" in content
    names = sorted(p.name for p in output_images(site, page, content))
    assert len(names) == 8 and all(n.startswith("ballbot_") for n in names), names
    assert all(p.is_file() for p in output_images(site, page, content))


def test_docs_api_reference_documents_the_modules(site):
    for page, module, name in [("planner", "planning.planner", "plan"), ("properties", "properties.check", "check"),
                               ("simulation", "loop.simulation", "simulate"), ("shape_plan", "planning.shape_plan", "ShapePlan"),
                               ("visualize", "view.visualize", "write_html"), ("control", "loop.control", "design_controllers")]:
        content = article(site / "api" / f"{page}.html")
        assert f'id="shapeplan.{module}.{name}"' in content, f"shapeplan.{module}.{name} is not documented"


def test_docs_tutorial_playback_renders_in_chromium(site):
    sys.path.insert(0, str(Path(__file__).parent))
    from browser_utils import browser_missing

    missing = browser_missing()
    if missing:
        pytest.skip(f"browser test skipped: {missing}")
    # The fragment scrolls the iframe into view: Chromium does not render an off-screen
    # file:// iframe, and check_page would wait for its frames without a limit. For the same
    # reason the check runs in a child process with a timeout.
    url = (site / "tutorials" / "ballbot.html").as_uri() + "#playback-ballbot"
    code = ("import json, sys; sys.path.insert(0, sys.argv[1]); from browser_utils import check_page; "
            "print(json.dumps(check_page(sys.argv[2], viewport=(1280, 900))))")
    result = subprocess.run([sys.executable, "-c", code, str(Path(__file__).parent), url],
                            capture_output=True, text=True, timeout=BROWSER_TIMEOUT)
    assert result.returncode == 0, result.stderr[-4000:]
    report = json.loads(result.stdout.strip().splitlines()[-1])
    assert report["page_errors"] == [] and report["console_errors"] == [], report
    assert report["external_requests"] == [], f"the page reached out: {report['external_requests']}"
    assert any(m.startswith("/meshcat/ballbot/visuals/") for m in report["meshes"]), report["meshes"]
    assert "/meshcat/paths/desired" in report["lines"]
    assert report["canvas"]["distinct_colors"] > 100 and report["canvas"]["content_fraction"] > 0.002
    animation = report["animation"]
    assert animation is not None and animation["playing"] and animation["moved"]


def test_docs_own_loop_tutorial_drives_mujoco_from_outside(site):
    content = article(site / "tutorials" / "own_loop.html")
    assert "tracking error: max" in content and "<img" in content
    tutorial = (Path(__file__).resolve().parents[1] / "docs" / "tutorials" / "own_loop.py").read_text()
    assert "shapeplan._" not in tutorial and "._" not in tutorial.replace("mujoco._", "")  # nothing private
