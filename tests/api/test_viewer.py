"""The browser viewer in a real browser: Debian's chromium, headless, driven by chromedriver through selenium,
loads the page viser serves, the test waits for the scene, takes screenshots and checks that each recording
is drawn in its colour where the side-by-side layout puts it, and that moving the timeline (the page's own
slider, by keyboard) changes the picture."""
import io
import shutil
import time

import numpy as np
import pytest

import locotest
from locotest.scene import colour
from locotest.viewer import Viewer

# selenium is in the test extra, chromium and chromium-driver in tools/bootstrap.sh: make test installs them
from selenium import webdriver
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.by import By
from selenium.webdriver.common.keys import Keys

CHROMIUM = shutil.which("chromium")
DRIVER = shutil.which("chromedriver")


def walk(engine):
    w = locotest.World(engine)
    c = w.add_character("instant", controller="normal")
    rec = w.record(c, hz=30)
    w.run(3.0)
    return rec


@pytest.fixture(scope="module")
def browser():
    assert CHROMIUM and DRIVER, "Debian's chromium and chromium-driver are missing: tools/bootstrap.sh installs them"
    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    # no GPU here: WebGL on SwiftShader, chromium's software rasteriser
    for a in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--window-size=1000,700",
              "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist"):
        opts.add_argument(a)
    d = webdriver.Chrome(service=Service(DRIVER), options=opts)
    yield d
    d.quit()


def screenshot(d) -> np.ndarray:
    from PIL import Image
    return np.asarray(Image.open(io.BytesIO(d.get_screenshot_as_png())).convert("RGB"))


def mask(img, rgb):
    img = img.astype(float)
    want = np.asarray(rgb) / sum(rgb)
    got = img / np.maximum(img.sum(axis=-1, keepdims=True), 1)
    return (np.abs(got - want).sum(axis=-1) < 0.12) & (img.max(axis=-1) > 60)


def wait_for(cond, seconds, what):
    t = time.time()
    while time.time() - t < seconds:
        if cond():
            return
        time.sleep(0.25)
    raise AssertionError(f"waited {seconds} s for {what}")


@pytest.mark.slow
def test_viewer_draws_each_recording_and_follows_the_timeline(browser):
    engines = ["ode", "bullet"] if "bullet" in locotest.engines() else locotest.engines()[:2]
    recs = [walk(e) for e in engines]
    with Viewer(recs, port=0, layout="side") as v:
        browser.get(v.url)
        wait_for(lambda: browser.find_elements(By.TAG_NAME, "canvas") and v.server.get_clients(), 60,
                 "the page's canvas and its websocket")

        def drawn():
            img = screenshot(browser)
            return all(mask(img, colour(i)).sum() > 150 for i in range(len(recs)))

        wait_for(drawn, 60, "both characters to be drawn")
        before = screenshot(browser)
        # each in its colour, side by side in order: the first one's pixels left of the second one's
        xs = []
        for i in range(len(recs)):
            ys, x = np.nonzero(mask(before, colour(i)))
            assert len(x) > 150, f"{engines[i]} is not drawn"
            xs.append(np.median(x))
            # standing on the ground, in the middle band of the page
            assert 0.2 * before.shape[0] < np.median(ys) < 0.9 * before.shape[0]
        assert xs[0] < xs[1], f"{engines[0]} should be left of {engines[1]}: median x {xs}"

        # move the timeline from the page: focus the time slider's thumb and press End
        thumb = browser.find_elements(By.CSS_SELECTOR, "[role='slider']")[0]
        thumb.click()
        thumb.send_keys(Keys.END)
        wait_for(lambda: v.time > v.t1 - 0.05, 20, "the server to see the slider move")
        # the browser redraws when the server's new poses arrive: on a loaded machine that can take seconds
        # and each character's new pose may arrive in a redraw of its own: wait for the picture and for every one
        def changed():
            img = screenshot(browser)
            fraction = (np.abs(img.astype(int) - before.astype(int)).max(axis=-1) > 40).mean()
            moved = [(mask(before, colour(i)) ^ mask(img, colour(i))).sum() > 100 for i in range(len(recs))]
            return fraction, moved

        t = time.time()
        fraction, moved = changed()
        while (fraction <= 0.002 or not all(moved)) and time.time() - t < 30:
            time.sleep(0.5)
            fraction, moved = changed()
        assert fraction > 0.002, f"the picture did not change when the timeline moved ({fraction:.4f} of pixels)"
        for i in range(len(recs)):
            assert moved[i], f"{engines[i]} did not move with the timeline"

        # the contact forces toggle on as green arrows at the feet, the pelvis paths as lines on the ground
        def green(img):
            # the arrows are green, lit: green leads both other channels (nothing else in the scene does)
            img = img.astype(int)
            return int(((img[..., 1] - np.maximum(img[..., 0], img[..., 2])) > 25).sum())

        # back to 1.5 s: wait for the new pose to be drawn and the picture to hold still, not a fixed time
        at_end = screenshot(browser)
        v.set_time(1.5)

        def differs(a, b):
            return (np.abs(a.astype(int) - b.astype(int)).max(axis=-1) > 40).mean()

        wait_for(lambda: differs(screenshot(browser), at_end) > 0.002, 30, "the pose at 1.5 s to be drawn")

        def settle(img):
            # screenshots until two in a row agree: the last message's redraw is on the page
            t = time.time()
            while time.time() - t < 20:
                time.sleep(0.5)
                again = screenshot(browser)
                if differs(again, img) < 0.0005:
                    return again
                img = again
            return img

        plain = settle(screenshot(browser))
        v.show_grf.value = True
        wait_for(lambda: green(screenshot(browser)) > green(plain) + 100, 20, "the contact force arrows")
        # the arrows may hide a little of each character: the paths are counted against the picture with arrows
        with_arrows = settle(screenshot(browser))
        v.show_path.value = True
        plain_px = [mask(with_arrows, colour(i)).sum() for i in range(len(recs))]

        def paths_drawn():
            img = screenshot(browser)
            return [mask(img, colour(i)).sum() > plain_px[i] + 50 for i in range(len(recs))]

        t = time.time()
        drawn_paths = paths_drawn()
        while not all(drawn_paths) and time.time() - t < 20:
            time.sleep(0.5)
            drawn_paths = paths_drawn()
        for i in range(len(recs)):
            assert drawn_paths[i], f"{engines[i]}'s COM path is not drawn"


def test_viewer_rejects_a_bad_layout():
    with pytest.raises(ValueError, match="layout must be one of side, overlay"):
        Viewer(walk("ode"), port=0, layout="grid")
