"""A real browser on the live web dashboard: Debian's chromium driven by Playwright."""

import os
import shutil
import signal
import subprocess
from pathlib import Path

import pytest

from tests.helpers import kill_quietly, line_count, start_paced_troupe, wait_until

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
SCREENSHOT = Path(__file__).resolve().parents[2] / "docs" / "images" / "dashboard.png"
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
]

TESSERACT = shutil.which("tesseract")
#: Views and entities whose names the viewer draws into its canvas (read back by OCR: the
#: viewer renders everything, text included, into one WebGL canvas).
EXPECTED_NAMES = ("Arena", "table leader", "Reinforcement", "Radio log", "bookcase", "leader")

pytestmark = [
    pytest.mark.integration,
    pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="Debian's chromium is not installed"),
    pytest.mark.skipif(TESSERACT is None, reason="Debian's tesseract-ocr is not installed"),
]


def text_in(png: Path) -> str:
    assert TESSERACT is not None
    done = subprocess.run([TESSERACT, str(png), "-"], capture_output=True, text=True, timeout=60)
    return done.stdout


def non_blank(png: bytes) -> bool:
    """More than a few colours in the screenshot: something was drawn."""
    from io import BytesIO

    import matplotlib.image

    pixels = matplotlib.image.imread(BytesIO(png), format="png")
    return bool(pixels[..., :3].std() > 0.05)


@pytest.mark.slow
@pytest.mark.timeout(240)
def test_the_web_viewer_shows_the_arena_of_a_live_run(tmp_path):
    from playwright.sync_api import sync_playwright

    runs = tmp_path / "runs"
    launcher = start_paced_troupe(runs, "--dashboard", "web")
    try:
        wait_until(
            lambda: runs.exists() and any(runs.iterdir()), timeout_secs=60, what="the run folder"
        )
        (run_dir,) = list(runs.iterdir())
        url_line: list[str] = []

        def url_printed() -> bool:
            log = run_dir / "dashboard.log"
            lines = log.read_text().splitlines() if log.exists() else []
            url_line[:] = [line for line in lines if line.startswith("dashboard: http")]
            return bool(url_line)

        wait_until(url_printed, timeout_secs=60, what="the dashboard URL")
        wait_until(
            lambda: line_count(run_dir / "log.jsonl") >= 5,
            timeout_secs=60,
            what="the run to be live",
        )
        url = url_line[0].removeprefix("dashboard: ")
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": 1400, "height": 900})
            page.goto(url)
            page.wait_for_selector("canvas", timeout=60_000)
            shots: list[bytes] = []

            def drawn() -> bool:
                shots[:] = [page.screenshot()]
                return non_blank(shots[0])

            wait_until(drawn, timeout_secs=90, what="the viewer to draw")
            # The viewer needs a moment after its first frame to lay out every view.
            wait_until(
                lambda: line_count(run_dir / "log.jsonl") >= 40,
                timeout_secs=90,
                what="more iterations to be drawn",
            )
            png = page.screenshot()
            title = page.title()
            browser.close()
        shot = tmp_path / "dashboard.png"
        shot.write_bytes(png)
        if os.environ.get("TALKBOTS_UPDATE_SCREENSHOT"):
            SCREENSHOT.write_bytes(png)
        assert non_blank(png)
        assert title == "Rerun Viewer"
        # OCR of a software-rendered canvas drops spaces and the odd letter: compare loosely,
        # and ask for most of the names, not all.
        seen = text_in(shot).lower().replace(" ", "")
        found = [name for name in EXPECTED_NAMES if name.lower().replace(" ", "") in seen]
        assert len(found) >= 3, f"only {found} legible in the screenshot"
    finally:
        launcher.send_signal(signal.SIGINT)
        try:
            launcher.wait(timeout=60)
        finally:
            kill_quietly(launcher.pid, signal.SIGKILL)
