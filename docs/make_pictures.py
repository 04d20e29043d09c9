"""The README's pictures, from a real report (``phongvsphys report ... --out REPORT``).

    python docs/make_pictures.py REPORT [--scene NAME] [--out docs]

writes, under ``--out``:

``lecture-vs-reference.png``
    the scene's ``lecture`` and reference renders side by side, each as the report's page shows
    it (exposure-matched to the reference, ``STEP@+0.png``), upscaled by whole pixels;
``overview.png``
    the page's overview table (the scenes x steps figure with each scene's headline bar), a
    screenshot of the element in headless Chromium at 1400 px;
``first-screen-1024.png``, ``first-screen-1400.png``, ``scene-1024.png``, ``scene-1400.png``
    the page's first screen and the scene's section at a projector's and a laptop's width.

Needs Chromium and chromedriver (``.ci/setup.sh`` installs them) and the project's Python
(mitsuba for the images). Nothing here computes a figure: the pictures are the report's own.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
from pathlib import Path
from urllib.parse import unquote

#: The long side of each render in the side-by-side picture, at least (whole-pixel upscaling).
PAIR_LONG_SIDE = 384
#: Grey gap between the two renders, in pixels.
GAP = 12


def _read_png(path: Path):
    import mitsuba as mi
    import numpy as np

    return np.asarray(mi.Bitmap(str(path)).convert(mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.UInt8, True))


def side_by_side(report: Path, scene: dict, out: Path) -> Path:
    """The ``lecture`` and reference images of ``scene`` (its report.json entry) in one PNG."""
    import mitsuba as mi
    import numpy as np

    images = {image["step"]: image for image in scene["images"]}
    reference = scene["budget"]["reference"]
    pair = [_read_png(report / unquote(images[step]["png"]["0"])) for step in ("lecture", reference)]
    factor = max(1, -(-PAIR_LONG_SIDE // max(pair[0].shape[:2])))
    pair = [np.repeat(np.repeat(p, factor, axis=0), factor, axis=1) for p in pair]
    gap = np.full((pair[0].shape[0], GAP, 3), 255, dtype=np.uint8)
    picture = np.ascontiguousarray(np.concatenate([pair[0], gap, pair[1]], axis=1))
    target = out / "lecture-vs-reference.png"
    mi.Bitmap(picture, mi.Bitmap.PixelFormat.RGB).write(str(target))
    return target


def screenshots(report: Path, index: int, out: Path) -> list[Path]:
    """The overview table and the first screen and scene ``index``'s section at 1024 and 1400 px."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    profile = tempfile.mkdtemp(prefix="chromium-")  # removed after the browser quits
    options = webdriver.ChromeOptions()
    options.binary_location = shutil.which("chromium")
    for argument in ("--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars", "--no-first-run",
                     f"--user-data-dir={profile}"):
        options.add_argument(argument)
    try:
        driver = webdriver.Chrome(service=Service(shutil.which("chromedriver")), options=options)
    except BaseException:
        shutil.rmtree(profile, ignore_errors=True)
        raise
    written = []
    try:
        for width in (1024, 1400):
            driver.set_window_size(width, 900)
            driver.get((report / "index.html").resolve().as_uri())
            driver.execute_script("window.scrollTo(0, 0)")
            written.append(out / f"first-screen-{width}.png")
            written[-1].write_bytes(driver.get_screenshot_as_png())
            driver.execute_script(f"document.getElementById('scene-{index}').scrollIntoView()")
            written.append(out / f"scene-{width}.png")
            written[-1].write_bytes(driver.get_screenshot_as_png())
        driver.set_window_size(1400, 1600)
        driver.execute_script("window.scrollTo(0, 0)")
        written.append(out / "overview.png")
        written[-1].write_bytes(driver.find_element("css selector", "table.overview").screenshot_as_png)
    finally:
        try:
            driver.quit()
        finally:
            shutil.rmtree(profile, ignore_errors=True)
    return written


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("report", type=Path, help="a report folder (index.html, report.json)")
    parser.add_argument("--scene", help="the scene of the side-by-side picture and the scene screenshots "
                                        "(default: the first that rendered)")
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parent, help="where to write")
    args = parser.parse_args(argv)
    try:
        data = json.loads((args.report / "report.json").read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        print(f"make_pictures: error: {args.report}: not a report folder ({type(exc).__name__}: {exc})",
              file=sys.stderr)
        return 2
    ok = [(i, s) for i, s in enumerate(data["scenes"], start=1) if s["status"] == "ok"]
    chosen = [(i, s) for i, s in ok if args.scene in (None, s["name"])][:1]
    if not chosen:
        print(f"make_pictures: error: no rendered scene {args.scene!r} in {args.report} "
              f"(rendered: {', '.join(s['name'] for _, s in ok) or 'none'})", file=sys.stderr)
        return 2
    import mitsuba as mi

    mi.set_variant("scalar_rgb")  # only Bitmap: no renders
    args.out.mkdir(parents=True, exist_ok=True)
    index, scene = chosen[0]
    for path in [side_by_side(args.report, scene, args.out), *screenshots(args.report, index, args.out)]:
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
