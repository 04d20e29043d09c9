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


def headless_chromium(width: int, height: int, logging: bool = False):
    """Debian's Chromium under selenium, headless, with a profile folder of its own (the flags
    the README's set-up notes give), its window ``width`` x ``height``; ``logging``: keep the
    browser console for ``driver.get_log("browser")``. The caller quits it."""
    import shutil
    import tempfile

    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = shutil.which("chromium")
    for argument in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                     "--no-first-run", f"--user-data-dir={tempfile.mkdtemp(prefix='chromium-')}",
                     f"--window-size={width},{height}"):
        options.add_argument(argument)
    if logging:
        options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    return webdriver.Chrome(service=Service(shutil.which("chromedriver")), options=options)
