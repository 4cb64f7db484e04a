"""The player and the report in a real browser: Debian's headless Chromium driven by
Selenium through Debian's chromedriver (``.ci/run`` installs both).

Each page is opened from a file:// URL; the test takes a screenshot (kept in
pytest's temporary directory), and checks that the page logged nothing to the
console, that the canvas is not blank, and that moving the scrubber changes
the drawn frame. It skips, saying why, only where Chromium or its driver is
not installed.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Any

import pytest

from gpdsl.cli import main
from tests.show_support import CREATURES, fake_run

CHROMIUM = next((p for p in (shutil.which("chromium"), "/usr/bin/chromium") if p and
                 os.path.exists(p)), None)
DRIVER = next((p for p in (shutil.which("chromedriver"), "/usr/bin/chromedriver") if p and
               os.path.exists(p)), None)
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--no-first-run")

pytestmark = pytest.mark.skipif(
    CHROMIUM is None or DRIVER is None,
    reason="Chromium and chromedriver are not installed (apt-get install chromium "
           "chromium-driver)")


@pytest.fixture(scope="module")
def browser(tmp_path_factory) -> Any:
    # Where Chromium is installed, Selenium must be too (the test extra has it):
    # a missing driver library is a broken setup, not a reason to skip.
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for flag in FLAGS:
        opts.add_argument(flag)
    opts.add_argument(f"--user-data-dir={tmp_path_factory.mktemp('chromium-profile')}")
    opts.add_argument("--window-size=1280,900")
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(DRIVER), options=opts)
    try:
        yield driver
    finally:
        driver.quit()


# The canvas as data: a digest of its pixels and how many distinct colours it has
# (sampled on a grid, so a blank or single-colour canvas is told apart cheaply).
# The pixels are read from a copy made for reading, so the page's own canvas is
# never read back (Chromium warns on the console about repeated readbacks).
_PIXELS = """
const c = document.getElementById('gp-canvas');
const copy = document.createElement('canvas');
copy.width = c.width; copy.height = c.height;
const cx = copy.getContext('2d', {willReadFrequently: true});
cx.drawImage(c, 0, 0);
const d = cx.getImageData(0, 0, c.width, c.height).data;
const colours = new Set();
let h = 0;
for (let i = 0; i < d.length; i += 4) {
  h = (Math.imul(h, 31) + (d[i] << 16 | d[i + 1] << 8 | d[i + 2])) | 0;
  if ((i / 4) % 7 === 0) colours.add(d[i] << 16 | d[i + 1] << 8 | d[i + 2]);
}
return [h, colours.size, c.width, c.height];
"""


def _open(driver: Any, path: Path) -> None:
    from selenium.webdriver.support.ui import WebDriverWait

    driver.get(path.resolve().as_uri())
    WebDriverWait(driver, 20).until(lambda d: d.execute_script(
        "return document.readyState === 'complete' && !!window.gpdslPlayer"))


def _check_player(driver: Any, shot: Path) -> None:
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    frames = driver.execute_script("return window.gpdslPlayer.frames")
    assert frames > 10
    driver.execute_script("window.gpdslPlayer.seek(0)")
    first = driver.execute_script(_PIXELS)
    assert first[2] > 100 and first[3] > 50
    assert first[1] > 5, "the canvas is blank or a single colour"
    readout = driver.find_element(By.ID, "gp-readout").text
    assert readout.startswith("t = 0.000 s") and f"frame 0 / {frames - 1}" in readout
    # Drive the scrubber itself, as a person would: focus it and press End.
    scrub = driver.find_element(By.ID, "gp-scrub")
    scrub.send_keys(Keys.END)
    assert driver.execute_script("return window.gpdslPlayer.frame()") == frames - 1
    assert f"frame {frames - 1} / {frames - 1}" in driver.find_element(By.ID, "gp-readout").text
    last = driver.execute_script(_PIXELS)
    assert last[0] != first[0], "the scrubber did not change the drawn frame"
    scrub.send_keys(Keys.HOME)
    assert driver.execute_script("return window.gpdslPlayer.frame()") == 0
    assert driver.execute_script(_PIXELS)[0] == first[0], "frame 0 is drawn the same twice"
    # Play: the button's label flips and frames advance; pause stops them.
    driver.find_element(By.ID, "gp-play").click()
    from selenium.webdriver.support.ui import WebDriverWait

    WebDriverWait(driver, 20).until(
        lambda d: d.execute_script("return window.gpdslPlayer.frame()") > 0)
    assert driver.find_element(By.ID, "gp-play").text == "Pause"
    driver.find_element(By.ID, "gp-play").click()
    assert driver.execute_script("return window.gpdslPlayer.playing()") is False
    driver.execute_script("window.gpdslPlayer.seek(Math.floor(window.gpdslPlayer.frames / 2))")
    driver.save_screenshot(str(shot))
    assert shot.stat().st_size > 10_000
    logs = driver.get_log("browser")
    assert logs == [], f"console output: {logs}"


def test_player_in_chromium(browser: Any, tmp_path: Path) -> None:
    from selenium.webdriver.common.by import By

    out = tmp_path / "walker-march"
    assert main(["play", f"{CREATURES}/walker.gp", "--controller", "march", "--seconds", "3",
                 "--no-gif", "--out", str(out)]) == 0
    _open(browser, Path(f"{out}.html"))
    _check_player(browser, tmp_path / "player.png")
    # the op-code playing is the one highlighted, and only it
    active = browser.find_elements(By.CSS_SELECTOR, "#gp-code .gp-op.gp-active")
    assert len(active) == 1
    op = browser.execute_script(
        "const s = JSON.parse(document.getElementById('gpdsl-scene').textContent);"
        "return s.frames.op[window.gpdslPlayer.frame()]")
    assert int(active[0].get_attribute("data-op")) == op


def test_report_in_chromium(browser: Any, tmp_path: Path) -> None:
    from selenium.webdriver.common.by import By

    run = fake_run(tmp_path / "run", "walker", "tree", generations=3, population=3)
    assert main(["report", str(run)]) == 0
    _open(browser, run / "report.html")
    charts = browser.find_elements(By.CSS_SELECTOR, "svg.gp-chart")
    assert len(charts) == 2 and all(c.size["width"] > 200 for c in charts)
    assert browser.find_elements(By.CSS_SELECTOR, ".gp-diff del")
    _check_player(browser, tmp_path / "report.png")
