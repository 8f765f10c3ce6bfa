"""The coaching console in a real Chromium (Debian's package, driven by Selenium through its chromedriver).

A tiny coached run with ``coach=human`` prints the console's URL; the browser opens it, sees the rollout's
frames, makes a correction with a slider and with keys, previews it, applies it, ends the session, skips the next one,
and the run finishes with that correction executed and logged. ``.ci/run`` installs the browser; without one
these tests are skipped, unless ``RUS_COACH_REQUIRE_BROWSER=1`` makes that an error (for setups that promise one);
``RUS_COACH_SCREENSHOT_DIR=docs/images`` saves the console's screenshots there (the README's pictures).
"""

import json
import os
import shutil
import time
from pathlib import Path

import pytest
import torch

from conftest import ROOT, console_url, start_human_run

CHROMIUM, DRIVER = shutil.which("chromium"), shutil.which("chromedriver")
if not (CHROMIUM and DRIVER):
    if os.environ.get("RUS_COACH_REQUIRE_BROWSER"):
        raise RuntimeError(
            "the browser tests need Debian's chromium and chromium-driver (apt-get install chromium "
            "chromium-driver): not found"
        )
    pytest.skip("no chromium / chromedriver (apt-get install chromium chromium-driver)", allow_module_level=True)

from selenium import webdriver  # noqa: E402
from selenium.webdriver.chrome.service import Service  # noqa: E402
from selenium.webdriver.common.by import By  # noqa: E402
from selenium.webdriver.common.keys import Keys  # noqa: E402
from selenium.webdriver.support import expected_conditions as ready  # noqa: E402
from selenium.webdriver.support.ui import WebDriverWait  # noqa: E402


@pytest.fixture
def browser():
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--window-size=1100,800"):
        options.add_argument(flag)
    driver = webdriver.Chrome(service=Service(DRIVER), options=options)  # no driver download: Debian's
    yield driver
    driver.quit()


@pytest.fixture
def server():
    """A coaching console's server on a free port, closed after the test (before the browser quits)."""
    from rus_coach.coaching.console.server import ConsoleServer

    server = ConsoleServer()
    yield server
    server.close()


def _shot(driver, name: str, tmp_path: Path) -> None:
    folder = Path(os.environ.get("RUS_COACH_SCREENSHOT_DIR", tmp_path))
    folder = folder if folder.is_absolute() else ROOT / folder
    folder.mkdir(parents=True, exist_ok=True)
    driver.save_screenshot(str(folder / name))


def _connect(browser, server) -> None:
    """Open the console and wait for its websocket."""
    browser.get(server.url)
    WebDriverWait(browser, 30).until(lambda d: d.execute_script("return socket && socket.readyState === 1"))


def _show_rollout(browser, server) -> None:
    """Open the console on a published 5-step rollout without frames."""
    _connect(browser, server)
    server.publish(
        {
            "type": "rollout",
            "session": 1,
            "training_step": 0,
            "steps": 5,
            "focus": None,
            "frames": 0,
            "limits": [[-0.05, 0.05]] * 6,
            "quality_gt": [1, 2, 3, 2, 1],
            "quality": None,
        },
        [],
    )
    WebDriverWait(browser, 30).until(ready.text_to_be_present_in_element((By.ID, "status"), "Rollout of"))


def test_a_person_coaches_a_run_from_the_browser(browser, tmp_path):
    run = tmp_path / "human"
    process = start_human_run(run, timeout_s=120)
    try:
        url = console_url(process)
        start = time.perf_counter()
        browser.get(url)
        wait = WebDriverWait(browser, 60)
        wait.until(
            lambda d: d.execute_script(
                "const f = document.getElementById('frame'); return f.complete && f.naturalWidth > 0"
            )
        )
        shown_s = time.perf_counter() - start
        assert "session 1" in browser.find_element(By.ID, "session").text

        # a correction point with the keys, x with its slider (arrow keys on the focused range), roll with a key
        for _ in range(3):
            browser.find_element(By.TAG_NAME, "body").send_keys("]")
        slider = browser.find_element(By.ID, "a_x")
        slider.send_keys(Keys.ARROW_RIGHT * 5)
        browser.find_element(By.TAG_NAME, "body").send_keys("e")
        x, roll = (float(browser.find_element(By.ID, f"a_{n}").get_attribute("value")) for n in ("x", "roll"))
        assert x > 0 and roll > 0
        t_c = int(browser.find_element(By.ID, "tc").get_attribute("value"))
        # preview it: the corrected trajectory's frames and ratings, before anything is executed
        browser.find_element(By.ID, "preview").click()
        wait.until(ready.text_to_be_present_in_element((By.ID, "status"), "preview: the corrected trajectory"))
        wait.until(
            lambda d: d.execute_script(
                "const f = document.getElementById('frame');"
                " return f.src.includes('/preview/') && f.complete && f.naturalWidth > 0"
            )
        )
        _shot(browser, "coaching_console.png", tmp_path)
        browser.find_element(By.ID, "apply").click()
        wait.until(ready.text_to_be_present_in_element((By.ID, "status"), "sent: correct"))
        # next: the executed correction as the session's next rollout (end the session there with done), or,
        # where it reached a high-quality image, the next session
        wait.until(ready.text_to_be_present_in_element((By.ID, "status"), "Rollout of"))
        if "session 1" in browser.find_element(By.ID, "session").text:
            browser.save_screenshot(str(tmp_path / "after_the_correction.png"))
            browser.find_element(By.ID, "done").click()
            wait.until(ready.text_to_be_present_in_element((By.ID, "session"), "session 2"))
        browser.find_element(By.ID, "skip").click()  # the second session: skipped
        assert process.wait(timeout=300) == 0, process.stderr.read()
    finally:
        process.kill()
    corrections = [json.loads(line) for line in (run / "corrections.jsonl").read_text().splitlines()]
    assert len(corrections) == 1 and corrections[0]["t_c_asked"] == t_c
    assert corrections[0]["a_c"][0] == pytest.approx(x) and corrections[0]["a_c"][2] == pytest.approx(roll)
    assert corrections[0]["group"] == "mixed"
    rows = (run / "coaching.csv").read_text().splitlines()
    header = rows[0].split(",")
    first, second = (dict(zip(header, r.split(","))) for r in rows[1:3])
    assert int(first["coach_buffer_rows"]) > 0 and second["coach_skipped"] == "1"
    assert (run / "status.json").is_file()
    print(f"page showed the rollout {shown_s:.2f} s after opening")


def test_a_wrong_token_gets_no_console(browser, server):
    browser.get(f"http://127.0.0.1:{server.port}/?token=guess")
    assert "wrong or missing token" in browser.find_element(By.TAG_NAME, "body").text


def test_a_correction_outside_the_limits_is_refused_on_the_page(browser, server):
    _show_rollout(browser, server)
    browser.execute_script(
        "socket.send(JSON.stringify({type: 'correct', t_c: 2, a_c: [0.5, 0, 0, 0, 0, 0], session: 1}))"
    )  # what a tampered page could send
    WebDriverWait(browser, 30).until(
        ready.text_to_be_present_in_element((By.ID, "status"), "outside the correction limits")
    )
    assert "error" in browser.find_element(By.ID, "status").get_attribute("class")
    assert server.answers.empty()


def test_an_unanswered_session_is_skipped_and_the_page_told(browser, server):
    from rus_coach.coaching.coach import SessionSkipped
    from rus_coach.coaching.human_coach import HumanCoach
    from rus_coach.coaching.session import run_session
    from rus_coach.envs import make_env

    _connect(browser, server)
    env = make_env("p0", batch_size=1, seed=0)
    coach = HumanCoach(server, timeout_s=2.0, announce=lambda text: None)
    with pytest.raises(SessionSkipped, match="no answer within"):
        run_session(
            env,
            lambda td: td.set("action", torch.zeros(1, 6)),
            coach,
            training_step=0,
            mu=1.0,
            max_corrections=2,
            steps=10,
        )
    WebDriverWait(browser, 30).until(
        ready.text_to_be_present_in_element((By.ID, "status"), "Waiting for a coaching session")
    )


def test_a_gamepads_left_stick_moves_the_position_sliders(browser, server):
    _show_rollout(browser, server)
    # a pad through the Gamepad API: the left stick pushed right and up (headless Chromium has no device)
    browser.execute_script("navigator.getGamepads = () => [{axes: [0.9, -0.9, 0, 0], buttons: []}]")
    WebDriverWait(browser, 30).until(
        lambda d: (
            float(d.find_element(By.ID, "a_x").get_attribute("value")) > 0.01
            and float(d.find_element(By.ID, "a_y").get_attribute("value")) > 0.01
        )
    )
    assert float(browser.find_element(By.ID, "a_roll").get_attribute("value")) == 0
