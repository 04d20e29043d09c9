"""What the hostile-input tests share: what a user sees (one error line) and whether anything
they had changed (a snapshot of a folder)."""

from pathlib import Path


def snapshot(folder: Path) -> dict:
    """Every file under ``folder`` with its bytes: equal snapshots mean nothing changed."""
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def one_error_line(stderr: str) -> str:
    """The one ``phongvsphys: error: ...`` line of ``stderr``; fails on a traceback or on more lines."""
    assert "Traceback" not in stderr, stderr
    errors = [line for line in stderr.splitlines() if line.startswith("phongvsphys: error: ")]
    assert len(errors) == 1, stderr
    return errors[0]


def rendered_step(tmp_path: Path, capsys, scene, *options, step: str = "lecture"):
    """``phongvsphys render SCENE --step STEP -o NEW.exr OPTIONS`` into a new file under
    ``tmp_path``; the image it wrote, an (H, W, 3) array. Fails with the command's stderr."""
    import mitsuba as mi
    import numpy as np

    from phongvsphys import cli

    path = tmp_path / f"{step}{len(list(tmp_path.iterdir()))}.exr"
    assert cli.main(["render", str(scene), "--step", step, "-o", str(path), *options]) == 0, capsys.readouterr().err
    return np.asarray(mi.Bitmap(str(path)))


def headless_chromium(width: int, height: int, logging: bool = False):
    """Debian's Chromium under selenium, headless, with a profile folder of its own (the flags
    the README's set-up notes give), its window ``width`` x ``height``; ``logging``: keep the
    browser console for ``driver.get_log("browser")``. The caller quits it; quitting removes
    the profile folder (about 3 MB each, which every browser test used to leave in the temp folder)."""
    import shutil
    import tempfile

    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    profile = tempfile.mkdtemp(prefix="chromium-")
    options = webdriver.ChromeOptions()
    options.binary_location = shutil.which("chromium")
    for argument in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                     "--no-first-run", f"--user-data-dir={profile}", f"--window-size={width},{height}"):
        options.add_argument(argument)
    if logging:
        options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    try:
        driver = webdriver.Chrome(service=Service(shutil.which("chromedriver")), options=options)
    except BaseException:
        shutil.rmtree(profile, ignore_errors=True)
        raise
    quit_browser = driver.quit

    def quit_and_remove_profile():
        try:
            quit_browser()
        finally:
            shutil.rmtree(profile, ignore_errors=True)

    driver.quit = quit_and_remove_profile
    return driver
