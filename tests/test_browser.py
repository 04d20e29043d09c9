"""The quick report in a real browser: Debian's headless Chromium, driven by selenium.

Opens the page from disk (``file://``, no server, no network) and checks what a reader
would: no console errors, every image loaded, the comparison controls change what is
shown, and the page is not blank. Chromium and chromedriver come from ``.ci/setup.sh``.
"""

import json
import tempfile
from pathlib import Path

import mitsuba as mi
import numpy as np
import pytest

import phongvsphys
from helpers import headless_chromium
from phongvsphys.report import QUICK_SIZE, QUICK_SPP, build_report

ROOT = Path(__file__).resolve().parents[1]
SCENES = [str(ROOT / "scenes" / "phong_spheres.xml"), str(ROOT / "scenes" / "lecture_point.xml")]
pytestmark = [pytest.mark.needs_browser, pytest.mark.slow]  # conftest: skipped, with the reason, without Chromium


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    """The quick report of two scenes, open in headless Chromium: (driver, report folder)."""
    phongvsphys.set_variant("llvm_ad_rgb")
    out = tmp_path_factory.mktemp("browser") / "report"
    build_report(SCENES, out, size=QUICK_SIZE, spp=QUICK_SPP)
    driver = headless_chromium(1280, 1600, logging=True)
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
    assert "lecture%40%2B0.png" in under.get_attribute("src") and "fresnel%40%2B0.png" in over.get_attribute("src")

    Select(box.find_element("css selector", ".step-b")).select_by_visible_text("shadows")
    assert "shadows%40%2B0.png" in over.get_attribute("src")
    assert "shadows.vs.lecture.delta.png" in delta.get_attribute("src")  # the map of the two selected steps

    box.find_element("css selector", ".swap").click()  # the two sides swap, and so do the selects
    assert "shadows%40%2B0.png" in under.get_attribute("src") and "lecture%40%2B0.png" in over.get_attribute("src")
    assert Select(box.find_element("css selector", ".step-a")).first_selected_option.text == "shadows"
    box.find_element("css selector", ".swap").click()

    driver.execute_script("const s = arguments[0]; s.value = 20; s.dispatchEvent(new Event('input'))",
                          box.find_element("css selector", ".split"))
    assert over.value_of_css_property("clip-path") == "inset(0px 0px 0px 20%)"

    # Two stops more exposure: four times the linear radiance, so a brighter picture.
    stack = box.find_element("css selector", ".stack")
    before = pixels(stack.screenshot_as_png).mean()
    Select(box.find_element("css selector", ".exposure")).select_by_value("2")
    wait_for_images(driver)
    assert "%40%2B2.png" in over.get_attribute("src") and "%40%2B2.png" in under.get_attribute("src")
    strip = driver.find_elements("css selector", "#scene-1 .filmstrip img")  # the scene's exposure, everywhere in it
    assert strip and all("%40%2B2.png" in img.get_attribute("src") for img in strip)
    assert all("%40%2B0.png" in img.get_attribute("src") for img in driver.find_elements("css selector", "#scene-2 .filmstrip img"))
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


def compare_state(box) -> dict:
    """What the widget shows and says: the selects, the two images' and the map's files, the captions.

    Read in one script (one WebDriver round trip instead of fifteen); ``text`` is what the
    reader sees (``innerText``, as WebDriver's ``.text``), ``src`` the resolved address."""
    state = box.parent.execute_script(
        """const box = arguments[0], one = s => box.querySelector(s);
        const chosen = s => { const e = one(s); return e.options[e.selectedIndex].text; };
        return {a: chosen('.step-a'), b: chosen('.step-b'), under: one('img.under').src, over: one('img.over').src,
                map: one('img.delta').src, map_shown: getComputedStyle(one('img.delta')).visibility === 'visible',
                caption: one('.compare-caption').innerText.trim(), map_caption: one('.delta-caption').innerText.trim()};""",
        box)

    def step_of(src):  # ./SCENE/STEP%40%2B0.png -> STEP
        return src.rsplit("/", 1)[1].split("%40")[0]

    return {**state, "under": step_of(state["under"]), "over": step_of(state["over"]),
            "map": state["map"].rsplit("/", 1)[1]}


@pytest.mark.slow
def test_the_map_is_of_the_two_selected_steps_and_changes_with_either_select(page):
    from selenium.webdriver.support.ui import Select

    driver, out = page
    box = driver.find_element("css selector", ".compare")
    steps = json.loads((out / "report.json").read_text())["scenes"][0]["budget"]["steps"]
    names = [s["name"] for s in steps]
    chain = json.loads((out / "report.json").read_text())["scenes"][0]["budget"]["chain"]
    seen = set()
    for a, b in [("lecture", "fresnel"), ("lecture", "shadows"), ("occlusion", "shadows"), ("occlusion", "indirect"),
                 ("indirect", "light_shapes")]:
        Select(box.find_element("css selector", ".step-a")).select_by_visible_text(a)
        Select(box.find_element("css selector", ".step-b")).select_by_visible_text(b)
        state = compare_state(box)
        earlier, later = sorted((a, b), key=names.index)
        expected = f"{later}.delta.png" if names.index(later) == names.index(earlier) + 1 else \
            f"{later}.vs.{earlier}.delta.png"
        assert state["map"] == expected and state["map_shown"]
        assert f"between {earlier} and {later}" in state["map_caption"]
        seen.add(state["map"])
        if names.index(later) == names.index(earlier) + 1:  # neighbours: the map's mean is the chain's figure
            record = next(c for c in chain if c["step"] == later)
            assert f"mean over the object pixels {record['delta']['ciede2000_matched']:.2f}" in state["map_caption"]
    assert len(seen) == 5  # every change of either select changed the map
    Select(box.find_element("css selector", ".step-b")).select_by_visible_text("light_shapes")
    Select(box.find_element("css selector", ".step-a")).select_by_visible_text("light_shapes")
    state = compare_state(box)
    assert not state["map_shown"] and "same step" in state["map_caption"]
    Select(box.find_element("css selector", ".step-a")).select_by_visible_text("lecture")
    Select(box.find_element("css selector", ".step-b")).select_by_visible_text("fresnel")


@pytest.mark.slow
def test_swapping_never_contradicts_the_selects_or_captions(page):
    from selenium.webdriver.support.ui import Select

    driver, _ = page
    box = driver.find_element("css selector", ".compare")
    rng = np.random.default_rng(1)
    options = [o.text for o in Select(box.find_element("css selector", ".step-a")).options]
    for turn in range(12):
        action = ["swap", "key", "a", "b"][turn % 4]
        if action == "swap":
            box.find_element("css selector", ".swap").click()
        elif action == "key":
            box.find_element("css selector", ".view-images").send_keys("s")
        else:
            Select(box.find_element("css selector", f".step-{action}")).select_by_visible_text(
                options[int(rng.integers(len(options)))])
        state = compare_state(box)
        assert state["under"] == state["a"] and state["over"] == state["b"], (action, state)
        assert state["caption"].startswith(f"left: {state['a']}, right: {state['b']} "), (action, state)
    Select(box.find_element("css selector", ".step-a")).select_by_visible_text("lecture")
    Select(box.find_element("css selector", ".step-b")).select_by_visible_text("fresnel")


@pytest.mark.slow
def test_zoom_keeps_whole_pixels_and_the_read_out_gives_both_exr_values(page):
    import re

    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.support.ui import WebDriverWait

    driver, out = page
    box = driver.find_element("css selector", ".compare")
    viewport = box.find_element("css selector", ".view-images")
    zoomed = viewport.find_element("css selector", ".zoomed")
    assert box.find_element("css selector", "img.under").value_of_css_property("image-rendering") == "pixelated"
    box.find_element("css selector", ".zoom-in").click()
    box.find_element("css selector", ".zoom-in").click()
    matrix = [float(v) for v in re.findall(r"-?[\d.]+", zoomed.value_of_css_property("transform"))]
    z, tx, ty = matrix[0], matrix[4], matrix[5]
    assert z == 3 and matrix[3] == 3  # whole multiples: one film pixel is 3x3 screen pixels of the display
    # the map's viewport follows the same view
    other = box.find_element("css selector", ".view-delta .zoomed").value_of_css_property("transform")
    assert other == zoomed.value_of_css_property("transform")
    width, height = int(viewport.get_attribute("data-width")), int(viewport.get_attribute("data-height"))
    display = viewport.size["width"] - 2  # inside the 1 px border
    # a point of the viewport; selenium's offsets are from the element's centre
    dx, dy = int(0.3 * display - display / 2), int(0.6 * display * height / width - display * height / width / 2)
    ActionChains(driver).move_to_element_with_offset(viewport, dx, dy).perform()
    readout = box.find_element("css selector", ".readout")
    WebDriverWait(driver, 10).until(lambda d: "loading" not in readout.text and "pixel (" in readout.text)
    text = readout.text
    x, y = (int(v) for v in re.search(r"pixel \((\d+), (\d+)\)", text).groups())
    ox, oy = viewport.size["width"] / 2 + dx - 1, viewport.size["height"] / 2 + dy - 1  # inside the border
    assert abs(x - (ox - tx) / z * width / display) <= 1 and abs(y - (oy - ty) / z * height / display) <= 1
    for side, step in (("left", "lecture"), ("right", "fresnel")):
        values = [float(v) for v in re.search(side + " " + step + r": RGB ([^\s;]+) ([^\s;]+) ([^\s;]+)", text).groups()]
        exr = np.asarray(mi.Bitmap(str(out / "phong_spheres" / f"{step}.exr")))[y, x]
        assert np.allclose(values, exr, rtol=6e-3, atol=1e-6), (side, values, exr)
    box.find_element("css selector", ".zoom-reset").click()
    assert box.find_element("css selector", ".zoom-level").text == "1\u00d7"


@pytest.mark.slow
def test_overview_cells_are_the_chain_figures_and_thumbnails_lead_to_their_scene(page):
    """Each cell is the step's exposure-matched estimate of report.json where it is resolved and
    "n.r." where it is not, grey exactly where it is not resolved; a thumbnail's link scrolls to
    that scene's section."""
    from phongvsphys.report_overview import UNRESOLVED

    driver, out = page
    data = json.loads((out / "report.json").read_text())
    rows = driver.find_elements("css selector", "table.overview tr")[1:]
    assert len(rows) == len(SCENES)
    grey = "rgb(%d, %d, %d)" % tuple(int(UNRESOLVED[i:i + 2], 16) for i in (1, 3, 5))
    for row, scene in zip(rows, data["scenes"]):
        cells = row.find_elements("css selector", "td.cell")
        chain = scene["budget"]["chain"]
        assert len(cells) == len(chain)
        for cell, record in zip(cells, chain):
            matched = record["matched"]["ciede2000"]
            shown = f"{matched['value']:.1f}" if matched["resolved"] else "n.r."
            assert cell.text.splitlines()[0] == shown, record["step"]
            background = cell.value_of_css_property("background-color").replace("rgba", "rgb").replace(", 1)", ")")
            assert (background == grey) == (not matched["resolved"]), (record["step"], matched)
            assert ("not resolved at" in cell.get_attribute("title")) == (not matched["resolved"])
    link = rows[1].find_element("css selector", "td.scene-cell a")
    assert link.find_element("css selector", "img.thumb").get_property("naturalWidth") > 0
    link.click()
    section = driver.find_element("id", "scene-2")
    assert abs(driver.execute_script("return arguments[0].getBoundingClientRect().top", section)) < 5
    assert data["scenes"][1]["name"] in section.find_element("css selector", "h2").text
    driver.execute_script("window.scrollTo(0, 0)")


@pytest.mark.slow
def test_the_headline_states_the_total_and_its_bar_is_the_matched_decomposition(page):
    """Each scene's headline gives report.json's lecture -> reference distance (raw and matched,
    with intervals); its bar's segments are the causes in chain order, their widths on screen
    in proportion to their mean squares (the positive ones), and the overview's small bar the same."""
    driver, out = page
    data = json.loads((out / "report.json").read_text())
    for index, scene in enumerate(data["scenes"], start=1):
        section = driver.find_element("id", f"scene-{index}")
        total = scene["budget"]["total"]
        text = section.find_element("css selector", ".headline-total").text
        raw, matched = total["raw"]["ciede2000"], total["matched"]["ciede2000"]
        assert f"CIEDE2000 {raw['value']:.1f}" in text and f"{raw['low']:.1f} to {raw['high']:.1f}" in text
        assert f"{matched['value']:.1f} ({matched['low']:.1f} to {matched['high']:.1f})" in text
        bars = [section.find_element("css selector", ".headline-bar"),
                driver.find_elements("css selector", "table.overview .headline-bar")[index - 1]]
        values = dict(scene["budget"]["shapley_detail"]["matched"]["values"])
        chain = [c["step"] for c in scene["budget"]["chain"]]
        for step in chain[chain.index("phong_direct") + 1:]:
            values[step] = next(c for c in scene["budget"]["chain"] if c["step"] == step)["matched"]["ciede2000"][
                "mean_square"]
        positive = {k: v for k, v in values.items() if v > 0}
        for bar in bars:
            segments = bar.find_elements("css selector", ".segment")
            assert [s.get_attribute("data-cause") for s in segments] == list(positive)
            width = bar.size["width"] - 2  # its border
            for s in segments:
                expected = width * positive[s.get_attribute("data-cause")] / sum(positive.values())
                assert abs(s.size["width"] - expected) <= 1.5, (s.get_attribute("data-cause"), s.size, expected)


@pytest.mark.slow
def test_first_screen_and_a_scene_fit_1024_and_1400_px(page):
    """At a projector's 1024 px and a laptop's 1400 px the page has no horizontal scroll bar, the
    overview's table fits, and the first screen shows it; the screenshots are kept for a person."""
    driver, out = page
    try:
        for width in (1024, 1400):
            driver.set_window_size(width, 900)
            driver.execute_script("window.scrollTo(0, 0)")
            inner = driver.execute_script("return document.documentElement.clientWidth")
            assert driver.execute_script("return document.documentElement.scrollWidth") <= inner
            table = driver.find_element("css selector", "table.overview")
            assert table.rect["x"] + table.rect["width"] <= inner
            assert table.rect["y"] < driver.execute_script("return window.innerHeight")  # on the first screen
            (out.parent / f"first-screen-{width}.png").write_bytes(driver.get_screenshot_as_png())
            driver.execute_script("document.getElementById('scene-1').scrollIntoView()")
            (out.parent / f"scene-{width}.png").write_bytes(driver.get_screenshot_as_png())
            bar = driver.find_element("css selector", "#scene-1 .headline-bar")
            assert bar.rect["x"] + bar.rect["width"] <= inner
    finally:
        driver.set_window_size(1280, 1600)
        driver.execute_script("window.scrollTo(0, 0)")


@pytest.mark.slow
def test_a_filmstrip_frame_compares_its_step_with_the_one_before(page):
    driver, _ = page
    section = driver.find_element("id", "scene-1")
    frames = section.find_elements("css selector", ".filmstrip .frame")
    assert [f.text.split(". ", 1)[1].replace(" ", "_") for f in frames] == list(
        json.loads((page[1] / "report.json").read_text())["steps"])
    driver.execute_script("arguments[0].click()", frames[4])
    state = compare_state(section.find_element("css selector", ".compare"))
    assert (state["a"], state["b"]) == (frames[3].text.split(". ", 1)[1].replace(" ", "_"),
                                        frames[4].text.split(". ", 1)[1].replace(" ", "_"))
    assert state["under"] == state["a"] and state["over"] == state["b"] and state["map"] == f"{state['b']}.delta.png"
    from selenium.webdriver.support.ui import Select
    Select(section.find_element("css selector", ".step-a")).select_by_visible_text("lecture")
    Select(section.find_element("css selector", ".step-b")).select_by_visible_text("fresnel")


@pytest.mark.slow
def test_the_overview_header_has_one_column_per_cell(page):
    """The header row: the scene, the headline, then each step once, above its cells."""
    driver, out = page
    steps = list(json.loads((out / "report.json").read_text())["steps"])[1:]
    header = driver.find_elements("css selector", "table.overview tr")[0].find_elements("css selector", "th")
    assert [h.text.replace(" ", "_") for h in header[2:]] == steps
    assert len(header) == 2 + len(steps) and header[1].text.startswith("lecture \u2192 reference")
    first = driver.find_elements("css selector", "table.overview tr")[1].find_elements("css selector", "td")
    assert len(first) == len(header)


def test_a_quit_browser_leaves_no_profile_folder_behind():
    """Each browser had a profile folder of its own in the temp folder and left it there
    (85 of them, 225 MB, after a few days of test runs): quitting removes it."""
    driver = headless_chromium(400, 300)
    try:
        profile = Path(driver.capabilities["chrome"]["userDataDir"])
        assert profile.is_dir() and profile.name.startswith("chromium-")
    finally:
        driver.quit()
    assert not profile.exists()
