"""The quick report in a real browser: Debian's headless Chromium, driven by selenium.

Opens the page from disk (``file://``, no server, no network) and checks what a reader
would: no console errors, every image loaded, the comparison controls change what is
shown, and the page is not blank. Chromium and chromedriver come from ``.ci/setup.sh``.
"""

import tempfile
from pathlib import Path

import mitsuba as mi
import numpy as np
import pytest

import phongvsphys
from phongvsphys.report import QUICK_SIZE, QUICK_SPP, build_report

ROOT = Path(__file__).resolve().parents[1]
SCENES = [str(ROOT / "scenes" / "phong_spheres.xml"), str(ROOT / "scenes" / "lecture_point.xml")]
pytestmark = [pytest.mark.needs_browser, pytest.mark.slow]  # conftest: skipped, with the reason, without Chromium


def _binaries():
    """Chromium and its WebDriver, wherever the PATH has them."""
    import shutil

    return shutil.which("chromium"), shutil.which("chromedriver")


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    """The quick report of two scenes, open in headless Chromium: (driver, report folder)."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    phongvsphys.set_variant("llvm_ad_rgb")
    out = tmp_path_factory.mktemp("browser") / "report"
    build_report(SCENES, out, size=QUICK_SIZE, spp=QUICK_SPP)
    chromium, chromedriver = _binaries()
    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    for argument in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                     "--no-first-run", f"--user-data-dir={tempfile.mkdtemp(prefix='chromium-')}",
                     "--window-size=1280,1600"):
        options.add_argument(argument)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(chromedriver), options=options)
    try:
        driver.get((out / "index.html").as_uri())
        wait_for_images(driver)
        yield driver, out
    finally:
        driver.quit()


def wait_for_images(driver, timeout: float = 30.0) -> None:
    from selenium.webdriver.support.ui import WebDriverWait

    WebDriverWait(driver, timeout).until(
        lambda d: d.execute_script("return Array.from(document.images).every(i => i.complete)"))


def pixels(png: bytes) -> np.ndarray:
    """A screenshot (PNG bytes) as an (H, W, C) array of 8-bit values."""
    with tempfile.NamedTemporaryFile(suffix=".png") as f:
        f.write(png)
        f.flush()
        return np.asarray(mi.Bitmap(f.name)).astype(np.float64)


@pytest.mark.slow
def test_no_console_errors(page):
    driver, _ = page
    driver.refresh()
    wait_for_images(driver)
    errors = [entry for entry in driver.get_log("browser") if entry["level"] in ("SEVERE", "WARNING")]
    assert errors == []


def test_every_image_loaded(page):
    driver, _ = page
    sizes = driver.execute_script(
        "return Array.from(document.images).map(i => [i.getAttribute('src'), i.naturalWidth])")
    # per scene: the two side-by-side renders, the comparison pair, the delta map and the chart
    assert len(sizes) >= 6 * len(SCENES)
    assert [src for src, width in sizes if not width > 0] == []


@pytest.mark.slow
def test_comparison_controls_change_what_is_shown(page):
    from selenium.webdriver.support.ui import Select

    driver, _ = page
    box = driver.find_element("css selector", ".compare")
    under, over = box.find_element("css selector", "img.under"), box.find_element("css selector", "img.over")
    delta = box.find_element("css selector", "img.delta")
    assert "lecture%40%2B0.png" in under.get_attribute("src") and "physical%40%2B0.png" in over.get_attribute("src")

    Select(box.find_element("css selector", ".step-b")).select_by_visible_text("shadows")
    assert "shadows%40%2B0.png" in over.get_attribute("src")
    assert "shadows.delta.png" in delta.get_attribute("src")  # the error view follows the right-hand step

    box.find_element("css selector", ".flip-toggle").click()  # the two sides swap
    assert "shadows%40%2B0.png" in under.get_attribute("src") and "lecture%40%2B0.png" in over.get_attribute("src")
    box.find_element("css selector", ".flip-toggle").click()

    driver.execute_script("const s = arguments[0]; s.value = 20; s.dispatchEvent(new Event('input'))",
                          box.find_element("css selector", ".split"))
    assert over.value_of_css_property("clip-path") == "inset(0px 0px 0px 20%)"

    # Two stops more exposure: four times the linear radiance, so a brighter picture.
    stack = box.find_element("css selector", ".stack")
    before = pixels(stack.screenshot_as_png).mean()
    Select(box.find_element("css selector", ".exposure")).select_by_value("2")
    wait_for_images(driver)
    assert "%40%2B2.png" in over.get_attribute("src") and "%40%2B2.png" in under.get_attribute("src")
    assert pixels(stack.screenshot_as_png).mean() > before * 1.3
    Select(box.find_element("css selector", ".exposure")).select_by_value("0")
    wait_for_images(driver)


@pytest.mark.slow
def test_screenshot_is_not_blank(page):
    driver, out = page
    shot = driver.get_screenshot_as_png()
    (out.parent / "screenshot.png").write_bytes(shot)  # for a person to look at
    image = pixels(shot)
    assert image.shape[0] > 500 and image.shape[1] > 500
    # Text, tables and renders on white: a blank (or all-white) page has no variance.
    assert image[..., :3].std() > 20
    assert (image[..., :3].mean(axis=-1) < 128).mean() > 0.01  # some dark ink
