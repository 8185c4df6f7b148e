"""The browser viewer in a real browser: Debian's chromium, headless, driven by chromedriver through selenium,
loads the page viser serves. The pictures checked are frames the page itself draws on request (viser's
get_render): the request travels the page's websocket behind every scene update sent before it, so each frame
shows the scene as the server last set it, with no waiting on when a screenshot happens to be taken. The test
checks that each recording is drawn in its colour where the side-by-side layout puts it, that moving the
timeline (the page's own slider, by keyboard) changes the picture, and that the force arrows and the paths
toggle on."""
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


def drawn_frame(client) -> np.ndarray:
    """The page's own rendering of its scene now, RGB (viser's get_render, lossless)."""
    img = client.get_render(600, 900, transport_format="png", timeout=120)
    return np.ascontiguousarray(img[..., :3]) * (img[..., 3:] > 0)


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


def test_viewer_draws_each_recording_and_follows_the_timeline(browser):
    engines = ["ode", "bullet"] if "bullet" in locotest.engines() else locotest.engines()[:2]
    recs = [walk(e) for e in engines]
    with Viewer(recs, port=0, layout="side") as v:
        browser.get(v.url)
        wait_for(lambda: browser.find_elements(By.TAG_NAME, "canvas") and v.server.get_clients(), 60,
                 "the page's canvas and its websocket")
        client = next(iter(v.server.get_clients().values()))
        v.set_time(v.t0)  # the scene and the camera as a time sets them, sent before the frame asked for next
        before = drawn_frame(client)
        # each in its colour, side by side in order: the first one's pixels left of the second one's
        xs = []
        for i in range(len(recs)):
            ys, x = np.nonzero(mask(before, colour(i)))
            assert len(x) > 150, f"{engines[i]} is not drawn ({len(x)} pixels of its colour)"
            xs.append(np.median(x))
            # standing on the ground, in the middle band of the page
            assert 0.2 * before.shape[0] < np.median(ys) < 0.9 * before.shape[0]
        assert xs[0] < xs[1], f"{engines[0]} should be left of {engines[1]}: median x {xs}"

        # move the timeline from the page: focus the time slider's thumb and press End; the server's own time
        # says when the page's message has arrived, and the frame asked for after it shows the new poses
        thumb = browser.find_elements(By.CSS_SELECTOR, "[role='slider']")[0]
        thumb.click()
        n = v.updates
        thumb.send_keys(Keys.END)
        wait_for(lambda: v.time > v.t1 - 0.05 and v.updates > n, 60, "the server to see the slider move")
        at_end = drawn_frame(client)
        fraction = (np.abs(at_end.astype(int) - before.astype(int)).max(axis=-1) > 40).mean()
        assert fraction > 0.002, f"the picture did not change when the timeline moved ({fraction:.4f} of pixels)"
        for i in range(len(recs)):
            moved = (mask(before, colour(i)) ^ mask(at_end, colour(i))).sum()
            assert moved > 100, f"{engines[i]} did not move with the timeline ({moved} pixels changed)"

        # the contact forces toggle on as green arrows at the feet, the pelvis paths as lines on the ground
        def green(img):
            # the arrows are green, lit: green leads both other channels (nothing else in the scene does)
            img = img.astype(int)
            return int(((img[..., 1] - np.maximum(img[..., 0], img[..., 2])) > 25).sum())

        def toggled(checkbox):
            n = v.updates
            checkbox.value = True
            wait_for(lambda: v.updates > n, 60, f"the scene update of '{checkbox.label}'")
            return drawn_frame(client)

        v.set_time(1.5)
        plain = drawn_frame(client)
        with_arrows = toggled(v.show_grf)
        assert green(with_arrows) > green(plain) + 100, f"no contact force arrows ({green(plain)} -> {green(with_arrows)})"
        # the arrows may hide a little of each character: the paths are counted against the picture with arrows
        with_paths = toggled(v.show_path)
        for i in range(len(recs)):
            plain_px, path_px = mask(with_arrows, colour(i)).sum(), mask(with_paths, colour(i)).sum()
            assert path_px > plain_px + 50, f"{engines[i]}'s COM path is not drawn ({plain_px} -> {path_px} pixels)"


def test_viewer_rejects_a_bad_layout():
    with pytest.raises(ValueError, match="layout must be one of side, overlay"):
        Viewer(walk("ode"), port=0, layout="grid")
