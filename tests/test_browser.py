"""The generated view in a real browser: headless Chromium (Debian's) driven by Playwright.

`scripts/test.sh` installs Chromium; without it these tests are skipped.
"""

from __future__ import annotations

import io
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

from cablekit.trajectory import reference_trajectory
from cablekit.viewer import write_view
from cablekit.viewer.render import GRAPH_ID

pytestmark = pytest.mark.browser

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "robots"

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
# The machine may have no network: without these flags Chromium tries to connect out.
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


@pytest.fixture(scope="module")
def browser():
    if CHROMIUM is None:
        pytest.skip("chromium is not installed (scripts/test.sh installs it)")
    sync_api = pytest.importorskip("playwright.sync_api")
    with sync_api.sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
        yield b
        b.close()


@pytest.fixture(scope="module")
def view_file(tmp_path_factory, cdsmg_b):
    path = tmp_path_factory.mktemp("view") / "view.html"
    ws = {
        "x": np.linspace(-1.0, 1.0, 6),
        "y": np.linspace(-1.0, 1.0, 6),
        "z": np.linspace(0.6, 2.0, 5),
        "mask": np.ones((6, 6, 5), bool),
        "margin": np.linspace(0.0, 1.0, 180).reshape(6, 6, 5),
    }
    write_view(cdsmg_b, path, trajectory=reference_trajectory(), workspace=ws, max_frames=60)
    return path


def _state(page):
    return page.evaluate(
        f"""() => {{
            const g = document.getElementById('{GRAPH_ID}');
            const i = g._fullData.findIndex(t => t.name === 'platform');
            return {{
                slider: g._fullLayout.sliders[0].active,
                platform_z: Array.from(g._fullData[i].z),
                title: g._fullLayout.title.text,
            }};
        }}"""
    )


def _non_background_pixels(png: bytes) -> int:
    from PIL import Image

    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
    background = np.median(img.reshape(-1, 3), axis=0)
    return int(np.count_nonzero(np.abs(img - background).sum(axis=-1) > 30))


def test_view_renders_and_plays(browser, view_file):
    page = browser.new_page(viewport={"width": 1100, "height": 750})
    errors = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(view_file.as_uri())
    page.wait_for_function(
        f"() => {{ const g = document.getElementById('{GRAPH_ID}');"
        " return g && g._fullLayout && g.querySelector('canvas'); }",
        timeout=60_000,
    )
    page.wait_for_timeout(1000)
    # The WebGL canvas of the 3-D scene shows the robot, not a blank area.
    canvas = page.locator(f"#{GRAPH_ID} canvas").first
    box = canvas.bounding_box()
    assert box and box["width"] > 300 and box["height"] > 300
    shot = page.screenshot(clip=box)
    assert _non_background_pixels(shot) > 2000
    before = _state(page)
    assert before["slider"] == 0 and "t = 0.00 s" in before["title"]
    page.get_by_text("Play", exact=True).click()
    deadline = time.monotonic() + 20
    after = before
    while time.monotonic() < deadline:
        page.wait_for_timeout(300)
        after = _state(page)
        if after["slider"] >= 3:
            break
    assert after["slider"] > before["slider"]
    assert after["title"] != before["title"]
    assert not np.allclose(after["platform_z"], before["platform_z"])  # it rose from P0
    page.get_by_text("Pause", exact=True).click()
    page.wait_for_timeout(500)
    paused = _state(page)["slider"]
    page.wait_for_timeout(800)
    assert _state(page)["slider"] == paused
    assert errors == []
    page.close()


def test_pixel_count_tells_blank_from_drawn():
    # The canvas check must be able to fail: a blank image has no non-background pixel.
    from PIL import Image, ImageDraw

    img = Image.new("RGB", (200, 100), "white")
    buf = io.BytesIO()
    img.save(buf, format="PNG")
    assert _non_background_pixels(buf.getvalue()) == 0
    ImageDraw.Draw(img).rectangle([10, 10, 59, 59], fill="navy")
    buf = io.BytesIO()
    img.save(buf, format="PNG")
    assert _non_background_pixels(buf.getvalue()) == 2500


# ---------------------------------------------------------------------------- layout
def _open(browser, path):
    page = browser.new_page(viewport={"width": 1100, "height": 750})
    page.goto(path.as_uri())
    page.wait_for_function(
        f"() => {{ const g = document.getElementById('{GRAPH_ID}');"
        " return g && g._fullLayout && g.querySelector('canvas'); }",
        timeout=60_000,
    )
    page.wait_for_timeout(500)
    return page


def _box(page, selector):
    loc = page.locator(selector)
    assert loc.count() >= 1, selector
    boxes = [loc.nth(i).bounding_box() for i in range(loc.count())]
    boxes = [b for b in boxes if b and b["width"] > 0 and b["height"] > 0]
    assert boxes, f"{selector} is not drawn"
    # The union of the element's boxes (a legend or a menu is several groups).
    x0 = min(b["x"] for b in boxes)
    y0 = min(b["y"] for b in boxes)
    x1 = max(b["x"] + b["width"] for b in boxes)
    y1 = max(b["y"] + b["height"] for b in boxes)
    return x0, y0, x1, y1


def _overlap(a, b) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def test_overlap_test_can_fail():
    assert _overlap((0, 0, 10, 10), (5, 5, 20, 20))
    assert not _overlap((0, 0, 10, 10), (10, 0, 20, 10))


def test_legend_names_are_for_people(browser, view_file):
    page = _open(browser, view_file)
    texts = page.locator(f"#{GRAPH_ID} .legend .legendtext").all_text_contents()
    assert {"exit points", "anchor points", "platform", "workspace"} <= set(texts), texts
    assert not any("_" in t for t in texts), texts
    page.close()


@pytest.fixture(scope="module")
def noted_view(tmp_path_factory, cdsmg_b):
    # 500 poses shown as 60 frames: the page has a notes line (saying so) besides the menus.
    from cablekit.viewer import build_scene, write_html

    t = np.linspace(0.0, 10.0, 500)
    s = np.sin(2 * np.pi * t / 10.0)
    p = np.column_stack([0.3 * s, 0.2 * s, 1.2 + 0.1 * s])
    ws = {
        "x": np.linspace(-1.0, 1.0, 6),
        "y": np.linspace(-1.0, 1.0, 6),
        "z": np.linspace(0.6, 2.0, 5),
        "mask": np.ones((6, 6, 5), bool),
        "margin": np.linspace(0.0, 1.0, 180).reshape(6, 6, 5),
    }
    scene = build_scene(cdsmg_b, p, times=t, workspace=ws, max_frames=60)
    assert scene.notes and scene.animated
    return write_html(scene, tmp_path_factory.mktemp("noted") / "view.html")


def test_buttons_legend_notes_and_toolbar_do_not_overlap(browser, noted_view):
    page = _open(browser, noted_view)
    page.get_by_text("Play", exact=True).click()
    page.wait_for_timeout(800)
    page.mouse.move(550, 300)  # plotly shows its toolbar while the mouse is over the graph
    page.wait_for_timeout(300)
    legend = _box(page, f"#{GRAPH_ID} .legend")
    play = _box(page, f"#{GRAPH_ID} .updatemenu-container")
    slider = _box(page, f"#{GRAPH_ID} .slider-container")
    toolbar = _box(page, f"#{GRAPH_ID} .modebar")
    notes = _box(page, "#cablekit-notes")
    assert not _overlap(legend, slider), (legend, slider)
    # The menus are the workspace toggle (top left, above the legend) and play/pause.
    menus = page.locator(f"#{GRAPH_ID} .updatemenu-container .updatemenu-button")
    for i in range(menus.count()):
        b = menus.nth(i).bounding_box()
        box = (b["x"], b["y"], b["x"] + b["width"], b["y"] + b["height"])
        assert not _overlap(box, legend), (menus.nth(i).text_content(), box, legend)
    assert play[3] > legend[3]  # the play buttons are below the legend
    assert not _overlap(notes, toolbar), (notes, toolbar)
    assert not _overlap(notes, legend), (notes, legend)
    page.close()


def _workspace_trace(page):
    return page.evaluate(
        f"""() => {{
            const g = document.getElementById('{GRAPH_ID}');
            const t = g.data.find(t => t.meta === 'workspace');
            return {{visible: t.visible !== false, opacity: t.marker.opacity}};
        }}"""
    )


def test_workspace_is_light_and_can_be_hidden(browser, view_file):
    page = _open(browser, view_file)
    w = _workspace_trace(page)
    assert w["visible"] is True and w["opacity"] <= 0.15
    page.get_by_text("Show / hide the workspace", exact=True).click()
    page.wait_for_timeout(300)
    assert _workspace_trace(page)["visible"] is False
    page.get_by_text("Show / hide the workspace", exact=True).click()
    page.wait_for_timeout(300)
    assert _workspace_trace(page)["visible"] is True
    page.close()


def test_no_alpha_on_a_robot_without_a_pulley(browser, tmp_path):
    import cablekit as ck

    robot = ck.load_robot(EXAMPLES / "spatial-8.yaml")
    assert robot.pulley is None
    path = tmp_path / "v.html"
    write_view(robot, path)
    page = _open(browser, path)
    title = page.evaluate(f"() => document.getElementById('{GRAPH_ID}')._fullLayout.title.text")
    texts = page.locator(f"#{GRAPH_ID} .legend .legendtext").all_text_contents()
    body = page.locator("body").inner_text()
    assert "alpha" not in title and not any("alpha" in t for t in texts)
    assert "alpha" not in body, body
    page.close()
