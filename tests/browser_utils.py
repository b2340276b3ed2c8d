"""Open a meshcat page in headless Chromium and report what it rendered (for the browser tests).

:func:`check_page` works on any page that holds a meshcat viewer, at top level (the playback
HTML of :mod:`shapeplan.view.visualize`) or in an iframe (a built tutorial page), so the docs tests
can check their pages the same way. It needs Debian's ``chromium`` at :data:`CHROMIUM` and
Playwright from PyPI (never ``playwright install``: that downloads a browser).
"""

from __future__ import annotations

import base64
import io
import os
import tempfile
import time
from urllib.parse import urlparse

import numpy as np

__all__ = ["CHROMIUM", "CHROMIUM_FLAGS", "browser_missing", "check_page"]

CHROMIUM = "/usr/bin/chromium"
#: Flags that make Debian's Chromium render WebGL through SwiftShader, offline
#: (Playwright adds ``--headless`` and the user-data-dir of the persistent context).
CHROMIUM_FLAGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
_GAP_S = 0.6  # [s] between the two reads of the animation
_LOCAL_HOSTS = {"localhost", "127.0.0.1", "::1", "[::1]"}
_LOCAL_SCHEMES = {"file", "data", "blob", "about"}

# The scene tree, flattened: one entry per node whose object is a mesh or a line. meshcat keeps
# a node's geometry in a child called "<object>"; the reported path is the node's.
_SCENE_JS = """
() => {
    const out = [];
    const walk = (node, path) => {
        const o = node.object;
        if (o && (o.isMesh || o.isLine)) {
            const p = path[path.length - 1] === "<object>" ? path.slice(0, -1) : path;
            out.push({path: "/" + p.join("/"), type: o.type, mesh: !!o.isMesh, line: !!o.isLine});
        }
        for (const [name, child] of Object.entries(node.children)) walk(child, path.concat([name]));
    };
    walk(viewer.scene_tree, []);
    return out;
}
"""
_ANIMATION_JS = """
() => {
    const a = viewer.animator;
    if (a.actions.length === 0) return null;
    const matrices = a.actions.map(x => {
        const o = x.getRoot();
        o.updateMatrixWorld(true);
        return Array.from(o.matrixWorld.elements);
    });
    return {playing: a.playing, duration: a.duration, time: Math.max(...a.actions.map(x => x.time)),
            matrices: matrices};
}
"""
# Two rendered frames, or half a second if the page does not render (rAF never fires then).
_TWO_FRAMES_JS = """
() => Promise.race([new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r))),
                    new Promise(r => setTimeout(r, 500))])
"""
# The WebGL canvas read back twice in one task (so the animation cannot move in between):
# with the user's content (everything under /meshcat) hidden, then shown.
_CANVAS_JS = """
() => {
    const content = viewer.scene_tree.children["meshcat"];
    const shown = content ? content.object.visible : true;
    if (content) content.object.visible = false;
    const without = viewer.capture_image();
    if (content) content.object.visible = shown;
    const with_ = viewer.capture_image();
    return [without, with_];
}
"""


def browser_missing() -> str | None:
    """Why :func:`check_page` cannot run here, or None."""
    if not os.access(CHROMIUM, os.X_OK):
        return f"no Chromium at {CHROMIUM} (Debian: apt-get install chromium)"
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "playwright is not installed (pip install playwright; never `playwright install`)"
    return None


def _is_local(url: str) -> bool:
    parsed = urlparse(url)
    return parsed.scheme in _LOCAL_SCHEMES or (parsed.scheme in ("http", "https", "ws", "wss")
                                               and parsed.hostname in _LOCAL_HOSTS)


def _pixels(data_url: str) -> np.ndarray:
    from PIL import Image

    header, _, payload = data_url.partition(",")
    if not header.startswith("data:image/png;base64"):
        raise ValueError(f"the canvas did not give a PNG: {header[:40]!r}")
    return np.asarray(Image.open(io.BytesIO(base64.b64decode(payload))).convert("RGBA"))


def _viewer_frame(page, timeout: float):
    """The page's frame (top level or an iframe) that holds a meshcat viewer with content."""
    from playwright.sync_api import Error as PlaywrightError

    deadline = time.monotonic() + timeout
    probe = "() => typeof viewer !== 'undefined' && !!viewer.scene_tree && !!viewer.scene_tree.children['meshcat']"
    while time.monotonic() < deadline:
        for frame in page.frames:
            try:
                if frame.evaluate(probe):
                    return frame
            except PlaywrightError:  # a frame that navigates or is detached while probed: try the next one
                continue
        page.wait_for_timeout(100)
    raise TimeoutError(f"no meshcat viewer with content appeared in {page.url} within {timeout} s")


def _settle(frame, timeout: float) -> None:
    """Wait until the scene stops growing (meshcat's commands arrive as asynchronous fetches)."""
    count = "() => [document.readyState, (" + _SCENE_JS.strip() + ")().length, viewer.animator.actions.length]"
    last, deadline = None, time.monotonic() + timeout
    while time.monotonic() < deadline:
        now = frame.evaluate(count)
        if now == last and now[0] == "complete" and now[1] > 0:
            return
        last = now
        frame.page.wait_for_timeout(250)


def check_page(url: str, *, screenshot: str | os.PathLike | None = None, seek: float | None = None,
               viewport: tuple[int, int] = (1280, 720), timeout: float = 30.0) -> dict:
    """Load ``url`` in headless Chromium and report what its meshcat viewer shows.

    Args:
        url: Page to open (``file://`` for a built page).
        screenshot: If given, save a PNG of the page there (after ``seek``).
        seek: If given, pause the animation at this time [s] before the screenshot.
        viewport: Window size (width, height) [px].
        timeout: Longest wait for the viewer to appear and its scene to settle [s].

    Returns:
        A dict with ``page_errors`` and ``console_errors`` (lists of str), ``requests`` (every
        URL the page asked for) and ``external_requests`` (those not ``file:``, ``data:``,
        ``blob:``, ``about:`` or localhost), ``meshes`` and ``lines`` (scene-tree paths, e.g.
        ``/meshcat/ballbot/visuals/ball_0``), ``canvas`` (``width``, ``height``,
        ``distinct_colors``: colours in the WebGL canvas read back; ``content_fraction``: share of
        its pixels that change when everything under ``/meshcat`` is hidden), ``animation``
        (None, or ``playing``, ``duration`` [s], ``actions``, ``times`` [s] and ``moved``: whether an
        animated object's world matrix changed between two reads ``gap_s`` apart, played from
        mid-animation), ``screenshot``
        (path or None) and ``seconds`` (wall time).
    """
    from playwright.sync_api import sync_playwright

    started = time.monotonic()
    report = {"url": url, "page_errors": [], "console_errors": [], "requests": [], "screenshot": None}
    with tempfile.TemporaryDirectory(prefix="shapeplan-chromium-") as profile, sync_playwright() as pw:
        context = pw.chromium.launch_persistent_context(
            profile, executable_path=CHROMIUM, headless=True, args=CHROMIUM_FLAGS,
            viewport={"width": viewport[0], "height": viewport[1]}, device_scale_factor=1,
        )
        try:
            page = context.new_page()
            page.on("pageerror", lambda exc: report["page_errors"].append(str(exc)))
            page.on("console", lambda msg: report["console_errors"].append(msg.text) if msg.type == "error" else None)
            page.on("request", lambda request: report["requests"].append(request.url))
            page.goto(url, wait_until="load", timeout=timeout * 1e3)
            frame = _viewer_frame(page, timeout)
            if frame is not page.main_frame:  # Chromium neither renders nor animates an off-screen iframe
                frame.frame_element().scroll_into_view_if_needed(timeout=timeout * 1e3)
            _settle(frame, timeout)
            scene = frame.evaluate(_SCENE_JS)
            report["meshes"] = sorted(n["path"] for n in scene if n["mesh"])
            report["lines"] = sorted(n["path"] for n in scene if n["line"])
            without, with_ = (_pixels(u) for u in frame.evaluate(_CANVAS_JS))
            changed = np.any(np.abs(with_.astype(int) - without.astype(int)) > 8, axis=2)
            report["canvas"] = {
                "width": int(with_.shape[1]), "height": int(with_.shape[0]),
                "distinct_colors": int(np.unique(np.ascontiguousarray(with_).view(np.uint32)).size),
                "content_fraction": float(changed.mean()),
            }
            first = frame.evaluate(_ANIMATION_JS)
            if first is None:
                report["animation"] = None
            else:
                # from mid-animation (a motion may start and end at rest), keep playing
                frame.evaluate("() => viewer.animator.seek(viewer.animator.duration / 2)")
                first = frame.evaluate(_ANIMATION_JS)
                page.wait_for_timeout(_GAP_S * 1e3)
                second = frame.evaluate(_ANIMATION_JS)
                moved = np.abs(np.subtract(first["matrices"], second["matrices"])).max(axis=1)
                report["animation"] = {
                    "playing": bool(first["playing"] and second["playing"]), "duration": first["duration"],
                    "times": [first["time"], second["time"]], "gap_s": _GAP_S, "actions": len(first["matrices"]),
                    "moved": bool(np.any(moved > 1e-6)),
                }
                if seek is not None:
                    frame.evaluate(f"() => {{ viewer.animator.pause(); viewer.animator.seek({float(seek)}); }}")
            if screenshot is not None:
                frame.evaluate(_TWO_FRAMES_JS)
                page.screenshot(path=str(screenshot))
                report["screenshot"] = str(screenshot)
        finally:
            context.close()
    report["external_requests"] = [u for u in report["requests"] if not _is_local(u)]
    report["seconds"] = time.monotonic() - started
    return report
