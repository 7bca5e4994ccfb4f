"""A real browser on the live web dashboard: Debian's chromium driven by Playwright, with
software rendering, on a troupe that keeps playing. The viewer draws everything (text too)
into one WebGL canvas, so what it shows is read back by OCR."""

import json
import os
import re
import shutil
import signal
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

from tests.helpers import (
    kill_with_descendants,
    line_count,
    start_paced_troupe,
    wait_until,
)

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
#: The viewer's lag behind the run, at most (the issue's "live stays live").
MAX_LAG_SECS = 2.0
#: Samples of the lag once the viewer has caught up with what it was sent before it opened.
LAG_SAMPLES = 3
CATCH_UP_SECS = 120
#: Where the blueprint puts the arena's view, as shares of the screenshot.
ARENA_VIEW = (0.0, 0.04, 0.6, 0.58)
#: The arena's names are ink; its bodies and outline lighter than this.
ARENA_INK = 140

pytestmark = [
    pytest.mark.integration,
    # The viewer's lag is a measure of this 2-core machine: beside another test's troupe the
    # browser's screenshots took up to 27 s and the lag 12-24 s.
    pytest.mark.alone,
    pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="Debian's chromium is not installed"),
    pytest.mark.skipif(TESSERACT is None, reason="Debian's tesseract-ocr is not installed"),
]


def text_in(
    png: Path,
    *,
    region: tuple[float, float, float, float] = (0, 0, 1, 1),
    ink: int | None = None,
    scale: int = 2,
) -> str:
    """The text tesseract finds in a region of a screenshot (left, top, right, bottom as
    shares of it), enlarged `scale` times and read as sparse text: labels scattered over
    views. `ink`: only pixels darker than this kept (the arena's names, in ink, beside
    lighter bodies)."""
    from PIL import Image

    assert TESSERACT is not None
    with Image.open(png) as image:
        left, top, right, bottom = region
        w, h = image.size
        part = image.convert("L").crop(
            (int(left * w), int(top * h), int(right * w), int(bottom * h))
        )
        big = part.resize((part.width * scale, part.height * scale), Image.LANCZOS)
        if ink is not None:
            big = big.point(lambda v: 0 if v < ink else 255)
    enlarged = png.with_suffix(".ocr.png")
    big.save(enlarged)
    command = [TESSERACT, str(enlarged), "-", "--psm", "11"]
    done = subprocess.run(command, capture_output=True, text=True, timeout=60)
    return done.stdout


def folded(text: str) -> str:
    """OCR of a software-rendered canvas drops spaces, confuses case and reads 1 as l (or
    i, or |): compare loosely."""
    return text.lower().replace(" ", "").translate(str.maketrans("li|", "111"))


@dataclass
class Sighting:
    """One screenshot: the newest iteration legible in it (the time cursor, the status), and
    the run's log times around it. The screenshot is taken somewhere between `before` and
    `after` (seconds, in a loaded chromium); its lag is counted from the middle."""

    shown: int
    before: float
    after: float
    played_at: float
    text: str

    @property
    def lag(self) -> float:
        return (self.before + self.after) / 2 - self.played_at

    def __str__(self) -> str:
        return (
            f"iteration {self.shown}: lag {self.lag:.2f} s "
            f"({self.before - self.played_at:.2f} to {self.after - self.played_at:.2f})"
        )


def played_at(log: Path) -> dict[int, float]:
    lines = log.read_text().splitlines()
    return {e["iteration"]: e["at"] for e in map(json.loads, lines[:-1] or lines)}


def sight(page, shot: Path, log: Path) -> Sighting | None:
    before = time.time()
    shot.write_bytes(page.screenshot())
    after = time.time()
    text = text_in(shot)
    # The time cursor reads "#1234", the status "iteration 1234"; the newest is the largest.
    numbers = [int(n) for n in re.findall(r"(?:iteration\s*|#\s?)(\d+)", text, re.IGNORECASE)]
    times = played_at(log)
    legible = [n for n in numbers if n in times]
    if not legible:
        return None
    shown = max(legible)
    return Sighting(shown, before, after, times[shown], text)


def open_viewer(launcher_runs: Path):
    wait_until(
        lambda: launcher_runs.exists() and any(launcher_runs.iterdir()),
        timeout_secs=60,
        what="the run folder",
    )
    (run_dir,) = list(launcher_runs.iterdir())
    urls: list[str] = []

    def url_printed() -> bool:
        log = run_dir / "dashboard.log"
        lines = log.read_text().splitlines() if log.exists() else []
        urls[:] = [
            line.removeprefix("dashboard: ") for line in lines if line.startswith("dashboard: http")
        ]
        return bool(urls)

    wait_until(url_printed, timeout_secs=60, what="the dashboard URL")
    wait_until(
        lambda: line_count(run_dir / "log.jsonl") >= 5, timeout_secs=60, what="the run to be live"
    )
    return run_dir, urls[0]


def watch_lag(page, tmp_path: Path, log: Path) -> list[Sighting]:
    """Sightings until the viewer caught up with its backlog (one within MAX_LAG_SECS), then
    LAG_SAMPLES more."""
    deadline = time.monotonic() + CATCH_UP_SECS
    seen: list[Sighting] = []
    while time.monotonic() < deadline:
        sighting = sight(page, tmp_path / f"shot{len(seen)}.png", log)
        if sighting is not None:
            seen.append(sighting)
            print(f"viewer: {sighting}")
            if sighting.lag <= MAX_LAG_SECS:
                break
    assert seen and seen[-1].lag <= MAX_LAG_SECS, (
        f"the viewer never came within {MAX_LAG_SECS} s of the run in {CATCH_UP_SECS} s: "
        + "; ".join(map(str, seen))
    )
    samples = []
    while len(samples) < LAG_SAMPLES:
        sighting = sight(page, tmp_path / f"sample{len(samples)}.png", log)
        assert sighting is not None, "no iteration legible in the viewer"
        print(f"viewer: {sighting}")
        samples.append(sighting)
    return samples


def stop(launcher: subprocess.Popen[str]) -> None:
    launcher.send_signal(signal.SIGINT)
    try:
        launcher.wait(timeout=60)
    finally:
        kill_with_descendants(launcher.pid)


@pytest.mark.slow
@pytest.mark.timeout(420)
@pytest.mark.parametrize("pace", ["50", None], ids=["pace-50", "default-pace"])
def test_the_web_viewer_stays_live_and_readable(tmp_path, pace):
    from playwright.sync_api import sync_playwright

    runs = tmp_path / "runs"
    launcher = start_paced_troupe(runs, "--dashboard", "web", pace=pace)
    try:
        run_dir, url = open_viewer(runs)
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": 1400, "height": 900})
            page.goto(url)
            page.wait_for_selector("canvas", timeout=60_000)
            samples = watch_lag(page, tmp_path, run_dir / "log.jsonl")
            title = page.title()
            browser.close()
    finally:
        stop(launcher)
    assert title == "Rerun Viewer"
    lags = [s.lag for s in samples]
    assert max(lags) <= MAX_LAG_SECS, "the viewer fell behind: " + "; ".join(map(str, samples))
    last = samples[-1]
    shots = [tmp_path / f"sample{k}.png" for k in range(len(samples))]
    png = shots[-1]
    if pace is not None and os.environ.get("TALKBOTS_UPDATE_SCREENSHOT"):
        SCREENSHOT.write_bytes(png.read_bytes())
    seen = folded(" ".join(s.text for s in samples))
    # Every label reads on its background: the robots' names and the zones' in the arena's
    # view, a table cell (a success rate with its tries, "1.00 (523)").
    # Read at two inks and sizes: each way misses a word now and then.
    readings = [
        text_in(png, region=ARENA_VIEW, ink=ink, scale=scale)
        for png in shots
        for ink, scale in ((ARENA_INK, 2), (ARENA_INK - 20, 4))
    ]
    arena = folded(" ".join(readings))
    for name in ("leader", "f1", "f2", "bright", "dark", "warm"):
        assert folded(name) in arena, f"{name!r} not legible in the arena: {arena!r}"
    assert folded("Lexicon") in seen, "the lexicon view is not legible"
    assert re.search(r"[01]\.\d\d\(\d+\)", seen), "no table cell legible in the screenshots"
    # Each robot's status line, as its LCD shows it.
    assert re.search(r"1c[0-9o]", seen) and "hrd" in seen, f"no LCD line legible: {last.text!r}"
