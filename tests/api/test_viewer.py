"""The browser viewer in a real browser: Debian's chromium, headless, driven by chromedriver through selenium,
loads the page viser serves. The pictures checked are frames the page itself draws on request (viser's
get_render): the request travels the page's websocket behind every scene update sent before it, so each frame
shows the scene as the server last set it, with no waiting on when a screenshot happens to be taken (the light
too: the viewer sends it, no environment map the page decodes on its own time). The tests check that each
recording is drawn in its colour where the side-by-side layout puts it, that moving the timeline (the page's
own slider, by keyboard) changes the picture, that the force arrows and the paths toggle on, that a staircase
walk shows its steps where the same poses over flat ground show the ground; and where the viewer listens (a
busy port, two viewers, the address it prints), the hosts it refuses and Ctrl-C."""
import queue
import re
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
import urllib.request
from functools import lru_cache

import numpy as np
import pytest

import locotest
from helpers import recorded_walk
from locotest.scene import colour
from locotest.viewer import Viewer

# selenium is in the test extra, chromium and chromium-driver in tools/bootstrap.sh: make test installs them
from selenium import webdriver
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.by import By
from selenium.webdriver.common.keys import Keys

CHROMIUM = shutil.which("chromium")
DRIVER = shutil.which("chromedriver")


@lru_cache(maxsize=None)
def short_walk():
    """A second of walk on ode: for the tests of where the viewer listens (they do not look at it)."""
    return recorded_walk(1.0)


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

        # move the timeline from the page: focus the time slider's thumb (as Tab does) and press End; the server's
        # own time says when the page's message has arrived, and the frame asked for after it shows the new poses.
        # Not a click on the thumb: the slider takes a click as the start of a drag, and the drag's end (the mouse
        # position, the start) can land after the key's value and undo it
        thumb = browser.find_elements(By.CSS_SELECTOR, "[role='slider']")[0]
        browser.execute_script("arguments[0].focus()", thumb)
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


# -- terrain -----------------------------------------------------------------------------------------------

def framed(v, client, t) -> np.ndarray:
    """The page's frame at time t, from where the viewer's follow camera puts it, aimed by the test and sent last.
    The page's connect callback aims the camera too, from a worker thread: once the page reports that aim (its
    offset from what it looks at is the viewer's), following is turned off and the camera set here, so two
    viewers' frames are taken from the same pose whichever message would otherwise have come last."""
    wait_for(lambda: np.allclose(np.asarray(client.camera.position) - np.asarray(client.camera.look_at),
                                 v.camera_offset, atol=1e-3), 60, "the page's camera placed on connect")
    v.follow.value = False
    v.set_time(t)
    target = v._centre(t)
    with client.atomic():
        client.camera.up_direction = (0.0, 1.0, 0.0)
        client.camera.position = tuple(target + v.camera_offset)
        client.camera.look_at = tuple(target)
    return drawn_frame(client)


def test_viewer_draws_the_staircase_a_recording_walked_on(browser, tmp_path):
    """A staircase walk viewed in chromium: the steps show, in their colour, in front of the character, where a
    view of the same poses over flat ground (the file without its terrain) has the grey ground."""
    from locotest import terrain
    from locotest.scene import TERRAIN_RGB
    w = locotest.World("ode", terrain=terrain.staircase(distance=1.0))
    c = w.add_character("instant", controller="normal")
    rec = w.record(c, hz=30)
    w.run(2.0)
    stairs = locotest.load_recording(rec.save(tmp_path / "stairs.npz"))
    assert stairs.terrain.pieces == rec.terrain.pieces
    flat = locotest.load_recording(tmp_path / "stairs.npz")
    flat.terrain = None
    frames = {}
    for name, r in (("stairs", stairs), ("flat", flat)):
        with Viewer(r, port=0) as v:
            browser.get(v.url)
            wait_for(lambda: browser.find_elements(By.TAG_NAME, "canvas") and v.server.get_clients(), 60,
                     "the page's canvas and its websocket")
            # 1.3 s: a step short of the staircase, which the camera sees between itself and the character
            frames[name] = framed(v, next(iter(v.server.get_clients().values())), 1.3)
    # the same poses from the same camera: the character covers the same pixels in both
    body = {name: mask(img, colour(0)) for name, img in frames.items()}
    assert body["stairs"].sum() > 500, f"the character is missing ({body['stairs'].sum()} pixels)"
    overlap = (body["stairs"] & body["flat"]).sum() / (body["stairs"] | body["flat"]).sum()
    assert overlap > 0.9, f"the two views are not of the same poses and camera (overlap {overlap:.3f})"
    steps = mask(frames["stairs"], TERRAIN_RGB)
    assert steps.mean() > 0.05, f"the steps are missing ({steps.mean():.4f} of the picture in their colour)"
    on_flat = mask(frames["flat"], TERRAIN_RGB).mean()
    assert on_flat < 0.1 * steps.mean(), f"flat ground has the steps' colour too ({on_flat:.4f} of the picture)"
    # the terrain's region differs from the flat-ground picture of the same poses
    diff = np.abs(frames["stairs"].astype(int) - frames["flat"].astype(int)).max(axis=-1)
    changed = np.mean(diff[steps] > 30)
    assert changed > 0.9, f"the terrain's region looks as over flat ground ({changed:.3f} of it differs)"
    # and lies in front of the character, below its feet in the picture
    ys, _ = np.nonzero(steps)
    feet = np.nonzero(body["stairs"])[0].max()
    assert np.median(ys) > feet, f"the steps are not in front of the character (rows {np.median(ys)}, feet {feet})"


# -- where it listens --------------------------------------------------------------------------------------

def busy_port():
    """A port that a plain socket listens on (and never answers): what another program holding 8080 is."""
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen(1)
    return s


def serves_the_page(url) -> bool:
    with urllib.request.urlopen(url, timeout=30) as r:
        return r.status == 200 and b"viser" in r.read().lower()


def test_a_busy_port_moves_on_and_each_viewer_gives_its_real_address():
    from locotest.viewer import view
    rec = short_walk()
    with busy_port() as held:
        port = held.getsockname()[1]
        # asked for the held port twice: each viewer listens elsewhere, says where, and serves its page there
        v1 = view(rec, port=port)
        v2 = view(rec, port=port)
        try:
            ports = []
            for v in (v1, v2):
                assert v.requested_port == port
                assert v.port == v.server.get_port() and v.port != port
                assert v.url == f"http://127.0.0.1:{v.port}"
                with socket.create_connection(("127.0.0.1", v.port), timeout=30):
                    pass
                assert serves_the_page(v.url)
                ports.append(v.port)
            assert ports[0] != ports[1], f"two viewers report the same port {ports}"
        finally:
            v1.close()
            v2.close()
    # port 0: the system's pick, reported as it is
    with Viewer(rec, port=0) as v:
        assert v.port > 0 and v.url.endswith(f":{v.port}") and serves_the_page(v.url)


@pytest.mark.parametrize("host, port, message", [
    ("0.0.0.0.0", 8080, "host '0.0.0.0.0' is neither an address nor a name that resolves"),
    ("name.invalid", 8080, "host 'name.invalid' is neither"),
    ("", 8080, "host must be an address or a name of this machine"),
    ("192.0.2.1", 8080, "cannot listen on 192.0.2.1 port 8080"),  # TEST-NET-1: no machine's address
    ("127.0.0.1", -1, r"port must be an integer in \[0, 65535\], got -1"),
    ("127.0.0.1", 65536, "got 65536"),
    ("127.0.0.1", True, "got True"),
])
def test_an_address_it_cannot_listen_on_is_refused_before_the_server_starts(host, port, message):
    from locotest.viewer import listen_port
    with pytest.raises(ValueError, match=message):
        listen_port(host, port)
    with pytest.raises(ValueError, match=message):
        Viewer(short_walk(), host=host, port=port)


def test_locotest_view_refuses_an_invalid_host_at_once():
    # before any walk (none is asked for: the default is a fresh one), a usage message, exit 2, no traceback
    r = subprocess.run([sys.executable, "-m", "locotest.cli", "view", "--host", "0.0.0.0.0"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert r.stderr.startswith("usage: locotest view") and "0.0.0.0.0" in r.stderr
    assert "Traceback" not in r.stderr


def test_locotest_view_prints_where_it_listens_and_stops_on_ctrl_c(tmp_path):
    """Served from a subprocess, with the asked-for port held: the line printed names the real port, the page is
    there, and Ctrl-C stops it cleanly (exit 0, no traceback, no 'release unlocked lock')."""
    short_walk().save(tmp_path / "walk.npz")
    with busy_port() as held, open(tmp_path / "stderr.txt", "w") as stderr:
        port = held.getsockname()[1]
        p = subprocess.Popen([sys.executable, "-m", "locotest.cli", "view", str(tmp_path / "walk.npz"),
                              "--port", str(port)], stdout=subprocess.PIPE, stderr=stderr, text=True)
        lines = queue.Queue()
        reader = threading.Thread(target=lambda: [lines.put(x) for x in p.stdout], daemon=True)
        reader.start()
        try:
            while True:
                line = lines.get(timeout=120)
                if line.startswith("locotest view:"):
                    break
            m = re.search(r"port (\d+) is busy, serving on http://127\.0\.0\.1:(\d+) ", line)
            assert m, line
            assert int(m.group(1)) == port and int(m.group(2)) != port
            assert serves_the_page(f"http://127.0.0.1:{m.group(2)}")
            p.send_signal(signal.SIGINT)
            rc = p.wait(timeout=120)
        finally:
            if p.poll() is None:
                p.kill()
            p.wait()
    reader.join(timeout=60)
    err = (tmp_path / "stderr.txt").read_text()
    assert rc == 0, (rc, err)
    assert "Traceback" not in err and "release unlocked lock" not in err, err
    rest = []
    while not lines.empty():
        rest.append(lines.get())
    assert any("locotest view: stopped" in x for x in rest), rest
