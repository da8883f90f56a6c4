"""The generated view in a real browser: headless Chromium (Debian's) driven by Playwright.

`scripts/test.sh` installs Chromium; without it these tests are skipped.
"""

from __future__ import annotations

import io
import shutil
import time

import numpy as np
import pytest

from cablekit.trajectory import reference_trajectory
from cablekit.viewer import write_view
from cablekit.viewer.render import GRAPH_ID

pytestmark = pytest.mark.browser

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
