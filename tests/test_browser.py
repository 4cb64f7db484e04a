"""The player and the report in a real browser: Debian's headless Chromium driven by
Selenium through Debian's chromedriver (``.ci/run`` installs both).

Each page is opened from a file:// URL; the test takes a screenshot (kept in
pytest's temporary directory), and checks that the page logged nothing to the
console, that the canvas is not blank, and that moving the scrubber changes
the drawn frame. Then what issue 10 asked of the pages, where only layout and
pixels tell: the report's player on the first screen and its program below,
foldable; long source lines wrapping with a hanging indent; motors and both
hips of a leg pair visible on the canvas; read-outs rounded; no ruler label cut
at the canvas's edges. It skips, saying why, only where Chromium or its driver
is not installed.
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
_CANVAS_DATA = """
const c = document.getElementById('gp-canvas');
const copy = document.createElement('canvas');
copy.width = c.width; copy.height = c.height;
const cx = copy.getContext('2d', {willReadFrequently: true});
cx.drawImage(c, 0, 0);
const d = cx.getImageData(0, 0, c.width, c.height).data;
"""
_PIXELS = _CANVAS_DATA + """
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
    assert readout.startswith("t = 0.000 s") and f"frame 1 / {frames}" in readout  # as `gpdsl play` counts them
    # Drive the scrubber itself, as a person would: focus it and press End.
    scrub = driver.find_element(By.ID, "gp-scrub")
    scrub.send_keys(Keys.END)
    assert driver.execute_script("return window.gpdslPlayer.frame()") == frames - 1
    assert f"frame {frames} / {frames}" in driver.find_element(By.ID, "gp-readout").text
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


# --- issue 10: layout, read-outs, motors, shared anchors, code pane, ruler ---------------

def _rect(driver: Any, selector: str) -> dict[str, float]:
    return driver.execute_script(
        "const r = document.querySelector(arguments[0]).getBoundingClientRect();"
        "return {top: r.top + window.scrollY, bottom: r.bottom + window.scrollY,"
        " height: r.height};", selector)


def test_report_shows_the_player_first_and_folds_the_program(browser: Any,
                                                             tmp_path: Path) -> None:
    from selenium.webdriver.common.by import By

    run = fake_run(tmp_path / "run", "walker", "tree", generations=2, population=2)
    assert main(["report", str(run)]) == 0
    _open(browser, run / "report.html")
    browser.execute_script("window.scrollTo(0, 0)")
    canvas, program = _rect(browser, "#gp-canvas"), _rect(browser, "#gp-program")
    charts, diff = _rect(browser, "#gp-fitness"), _rect(browser, ".gp-diff")
    # the whole player is on the first screen (1280x900), the program at the bottom
    assert canvas["top"] < 300 and canvas["bottom"] < browser.execute_script(
        "return window.innerHeight")
    assert canvas["top"] < charts["top"] < diff["top"] < program["top"]
    # the program can be folded and unfolded
    summary = browser.find_element(By.CSS_SELECTOR, "#gp-program > summary")
    assert browser.execute_script("return document.getElementById('gp-program').open")
    tall = _rect(browser, "#gp-program")["height"]
    browser.execute_script("arguments[0].scrollIntoView()", summary)
    summary.click()
    assert not browser.execute_script("return document.getElementById('gp-program').open")
    assert _rect(browser, "#gp-program")["height"] < tall / 2
    browser.execute_script("window.scrollTo(0, 0)")
    browser.save_screenshot(str(tmp_path / "report-top.png"))
    assert browser.get_log("browser") == []


# Where each line of the code pane starts and where its wrapped continuation
# starts: [first character x, leftmost x of later visual lines or null].
_HANGING = """
const out = [];
for (const line of document.querySelectorAll('#gp-code .gp-line')) {
  const walker = document.createTreeWalker(line, NodeFilter.SHOW_TEXT);
  let first = null, top = null, cont = null;
  for (let n = walker.nextNode(); n; n = walker.nextNode()) {
    for (let i = 0; i < n.length; i++) {
      if (/\\s/.test(n.data[i])) continue;
      const r = document.createRange();
      r.setStart(n, i); r.setEnd(n, i + 1);
      const b = r.getBoundingClientRect();
      if (first === null) { first = b.left; top = b.top; }
      else if (b.top > top + 2) cont = cont === null ? b.left : Math.min(cont, b.left);
    }
  }
  out.push([first, cont]);
}
return out;
"""


def test_the_code_pane_wraps_with_a_hanging_indent(browser: Any, tmp_path: Path) -> None:
    out = tmp_path / "walker-march"
    assert main(["play", f"{CREATURES}/walker.gp:march", "--seconds", "0.5", "--no-gif",
                 "--out", str(out)]) == 0
    _open(browser, Path(f"{out}.html"))
    lines = browser.execute_script(_HANGING)
    wrapped = [(a, b) for a, b in lines if a is not None and b is not None]
    assert wrapped, "no line of the code pane wraps: the test shows nothing"
    ch = browser.execute_script(
        "const s = document.createElement('span'); s.textContent = 'x'.repeat(10);"
        "document.getElementById('gp-code').appendChild(s);"
        "const w = s.getBoundingClientRect().width / 10; s.remove(); return w;")
    for first, cont in wrapped:
        assert cont >= first + 3 * ch, (first, cont)


# Exact colours in the canvas (read from a copy: see _PIXELS), and whether the
# columns at the left and right edges under the floor line hold anything but floor.
_HEX = """
const toHex = (d, i) => '#' + [d[i], d[i + 1], d[i + 2]]
  .map(v => v.toString(16).padStart(2, '0')).join('');
"""
_COLOURS = _HEX + _CANVAS_DATA + """
const found = {};
for (const hex of arguments[0]) found[hex] = 0;
for (let i = 0; i < d.length; i += 4) {
  const hex = toHex(d, i);
  if (hex in found) found[hex] += 1;
}
return found;
"""

_EDGES = _HEX + """
const S = JSON.parse(document.getElementById('gpdsl-scene').textContent);
const c = document.getElementById('gp-canvas');
const copy = document.createElement('canvas');
copy.width = c.width; copy.height = c.height;
const cx = copy.getContext('2d', {willReadFrequently: true});
const u = Math.max(1, c.height / 360), W = c.width;
const top = Math.ceil(c.height * (1 - S.view.floor) + 10 * u), rows = Math.floor(20 * u);
const floor = S.style.floor, bad = [];
for (let k = 0; k < window.gpdslPlayer.frames; k += 4) {
  window.gpdslPlayer.seek(k);
  cx.drawImage(c, 0, 0);
  for (const x of [0, 1, W - 2, W - 1]) {
    const d = cx.getImageData(x, top, 1, rows).data;
    for (let i = 0; i < d.length; i += 4) {
      const hex = toHex(d, i);
      if (hex !== floor) { bad.push([k, x, hex]); break; }
    }
  }
}
return bad;
"""


def _page(tmp_path: Path, name: str, controller: str, seconds: float, states=None,
          com_shift: float | None = None) -> Path:
    """A player page of an example, its states forced (``{component: state}``) in
    every frame, or its centre of mass moved ``com_shift`` cm behind the start."""
    from gpdsl.show.player import player_page
    from gpdsl.show.scene import scene
    from gpdsl.world.simulate import evaluate
    from tests.show_support import example

    m = example(name)
    creature = m.creature(name)
    r = evaluate(creature, m.find(controller), seconds, trajectory=True)
    sc = scene(r.trajectory, creature, fitness=r.fitness, distance=r.distance)
    names = [c["name"] for c in sc["components"]]
    for row in sc["frames"]["states"]:
        for comp, st in (states or {}).items():
            row[names.index(comp)] = st
    if com_shift is not None:
        sc["frames"]["com"] = [[sc["start"] - com_shift, c[1]] for c in sc["frames"]["com"]]
    path = tmp_path / f"{name}-{controller}.html"
    path.write_text(player_page(sc, m.find(controller), creature), encoding="utf-8")
    return path


def test_the_canvas_draws_motors_and_both_hips_of_a_pair(browser: Any, tmp_path: Path) -> None:
    from gpdsl.show.scene import MOTOR_COLORS, STATE_COLORS

    _open(browser, _page(tmp_path, "crank", "roll", 0.5, {"kick": 2, "spin": 2}))
    browser.execute_script("window.gpdslPlayer.seek(10)")
    found = browser.execute_script(_COLOURS, [MOTOR_COLORS[2], STATE_COLORS[2]])
    assert found[MOTOR_COLORS[2]] > 20 and found[STATE_COLORS[2]] > 20, found
    chip = browser.execute_script(
        "return getComputedStyle(document.querySelectorAll('.gp-chip')[1]).backgroundColor")
    assert chip == "rgb({}, {}, {})".format(*(int(MOTOR_COLORS[2][i:i + 2], 16)
                                              for i in (1, 3, 5)))
    _open(browser, _page(tmp_path, "walker", "trot", 0.5, {"fl": 0, "fr": 2, "bl": 1, "br": 1}))
    browser.execute_script("window.gpdslPlayer.seek(10)")
    found = browser.execute_script(_COLOURS, [STATE_COLORS[0], STATE_COLORS[2]])
    assert found[STATE_COLORS[0]] > 20 and found[STATE_COLORS[2]] > 20, found
    assert browser.get_log("browser") == []


def test_the_readout_rounds_and_the_ruler_is_not_cut(browser: Any, tmp_path: Path) -> None:
    from selenium.webdriver.common.by import By

    _open(browser, _page(tmp_path, "crank", "roll", 0.5, com_shift=1e-9))
    browser.execute_script("window.gpdslPlayer.seek(3)")
    readout = browser.find_element(By.ID, "gp-readout").text
    assert readout.endswith("distance 0.0 cm"), readout
    _open(browser, _page(tmp_path, "walker", "march", 3.0))
    assert browser.execute_script(_EDGES) == []
    assert browser.get_log("browser") == []
