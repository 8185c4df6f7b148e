"""An interactive 3D page for recordings, served locally by viser (docs/visualisation.md#the-browser-viewer).

``locotest view walk.npz`` or ``locotest.viewer.view(recordings)`` serves it; open the printed address in a
browser: play, pause and scrub the timeline, orbit the camera, the recordings overlaid or side by side, the
ground reaction forces and the path of each pelvis on or off.

Where it listens: the host is checked before the server starts (a name that does not resolve, or an address
not on this machine, is a ValueError), and a busy port is not an error: the viewer takes the next free one
above it, and ``Viewer.url`` (and the line ``locotest view`` prints) is the address the server really
listens on, as the server reports it.
"""
from __future__ import annotations

import errno
import numbers
import signal
import socket
import threading
import time
from typing import Sequence

import numpy as np

from .scene import TERRAIN_RGB, Sampler, check_recordings, colour, ground_height, quat_from_to, terrain_of

LAYOUTS = ("side", "overlay")
# a busy port: how many ports above it are tried (viser's own search is as long)
PORT_SEARCH = 1000


def _listen_addresses(host: str) -> list[tuple[int, tuple]]:
    """The (family, socket address) pairs a server listening on `host` binds, as asyncio's server resolves them
    (passive, TCP); a host that does not resolve is a ValueError."""
    if not isinstance(host, str) or not host.strip():
        raise ValueError(f"host must be an address or a name of this machine (e.g. 127.0.0.1), got {host!r}")
    try:
        infos = socket.getaddrinfo(host, None, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    except (OSError, ValueError) as e:  # gaierror; a name that is no name (a NUL, a label too long)
        why = getattr(e, "strerror", None) or str(e)
        raise ValueError(f"host {host!r} is neither an address nor a name that resolves ({why})") from None
    out = []
    for family, _, _, _, addr in infos:
        if (family, addr[0]) not in [(f, a[0]) for f, a in out]:
            out.append((family, addr))
    return out


def _bind_all(addresses, port: int) -> int:
    """Binds a socket on every address at `port` as the server will (SO_REUSEADDR, IPv6 sockets IPv6 only) and
    closes them; returns the port (the system's pick for 0, the same on every address). An OSError: that port
    cannot be listened on."""
    socks = []
    try:
        for family, addr in addresses:
            s = socket.socket(family, socket.SOCK_STREAM)
            socks.append(s)
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            if family == getattr(socket, "AF_INET6", None) and hasattr(socket, "IPV6_V6ONLY"):
                s.setsockopt(socket.IPPROTO_IPV6, socket.IPV6_V6ONLY, 1)
            s.bind((addr[0], port) + tuple(addr[2:]))
            port = s.getsockname()[1]
        return port
    finally:
        for s in socks:
            s.close()


def listen_port(host: str = "127.0.0.1", port: int = 8080) -> int:
    """The port a viewer asked for (host, port) will ask its server for: `port` when it is free on every address
    of `host`, else the next free one above it (up to PORT_SEARCH ports); for 0, a free one the system picks.
    The server may still move on if another program takes it first: ``Viewer.port`` is the one it got.

    Raises:
        ValueError: the host does not resolve or is not an address of this machine, the port is out of
            [0, 65535] or needs privileges, or no port in the search is free.
    """
    if isinstance(port, bool) or not isinstance(port, numbers.Integral) or not 0 <= port <= 65535:
        raise ValueError(f"port must be an integer in [0, 65535], got {port!r}")
    addresses = _listen_addresses(host)
    last = min(65535, int(port) + PORT_SEARCH - 1) if port else 0
    p = int(port)
    while True:
        try:
            return _bind_all(addresses, p)
        except OSError as e:
            if e.errno != errno.EADDRINUSE:
                where = f"{host} port {p}" if p else host
                raise ValueError(f"cannot listen on {where}: {e.strerror or e}") from None
            if p == 0 or p >= last:
                break
            p += 1
    raise ValueError(f"no free port on {host} from {port} to {last}" if port else f"no free port on {host}")


def _rgb255(c) -> tuple[int, int, int]:
    return tuple(int(round(255 * v)) for v in c)


def _capsule_mesh(p1, p2, radius: float, sections: int = 16):
    """Vertices and faces of a capsule between two points (trimesh builds it along z; we place it)."""
    import trimesh
    p1, p2 = np.asarray(p1, float), np.asarray(p2, float)
    d = p2 - p1
    length = float(np.linalg.norm(d))
    mesh = trimesh.creation.capsule(height=length, radius=radius, count=[sections, sections])
    v = np.asarray(mesh.vertices, float)
    if length > 1e-9:
        z = d / length
        # a rotation taking +z onto the segment
        axis = np.cross([0.0, 0.0, 1.0], z)
        s, c = np.linalg.norm(axis), z[2]
        if s > 1e-12:
            k = axis / s
            K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
            R = np.eye(3) + s * K + (1 - c) * K @ K
        else:
            R = np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
        v = v @ R.T
    v = v + (p1 + p2) / 2
    return v.astype(np.float32), np.asarray(mesh.faces, np.uint32)


class Viewer:
    """A viser server showing recordings; ``url`` is its address, ``close()`` stops it.

    Args:
        recordings: a ``locotest.Recording`` or a list of them (any engine's, live or loaded).
        host, port: where to serve (default 127.0.0.1). A busy port is not an error: the next free one above it
            is taken; port 0 takes one the system picks. ``port`` and ``url`` are where it really listens
            (``requested_port`` the one asked for).
        layout: ``"side"`` (the recordings side by side, ``spacing`` m apart) or ``"overlay"``.
        labels: one name per recording (default its engine).
    """

    def __init__(self, recordings, host: str = "127.0.0.1", port: int = 8080, layout: str = "side",
                 spacing: float = 1.2, labels: Sequence[str] | None = None):
        try:
            import viser
        except ImportError as e:
            raise ImportError("the viewer needs viser: pip install 'locotest[viz]'") from e
        self.recordings = check_recordings(recordings)
        if layout not in LAYOUTS:
            raise ValueError(f"layout must be one of {', '.join(LAYOUTS)}, got {layout!r}")
        if labels is not None and len(labels) != len(self.recordings):
            raise ValueError(f"labels: got {len(labels)} for {len(self.recordings)} recordings")
        self.labels = [r.engine for r in self.recordings] if labels is None else [str(x) for x in labels]
        # checked here: viser's server thread waits for good on a host it cannot bind (it tries 1000 ports)
        free = listen_port(host, port)
        self.server = viser.ViserServer(host=host, port=free, label="locotest", verbose=False)
        # where the server listens, as it reports it (it moves on if the port was taken meanwhile)
        self.host, self.port, self.requested_port = host, int(self.server.get_port()), int(port)
        self.spacing = float(spacing)
        # where a new page's camera sits, from what it looks at: front left, a little above
        self.camera_offset = np.array([2.6, 0.8, 3.2])
        self.samplers = [Sampler(r) for r in self.recordings]
        self.t0 = min(float(r.time[0]) for r in self.recordings)
        self.t1 = max(float(r.time[-1]) for r in self.recordings)
        self._lock = threading.RLock()
        # scene updates sent so far (a slider move, a toggle, the player): a test or a caller waits on it
        self.updates = 0
        self._build_scene()
        self._build_gui(layout)
        self._stop = threading.Event()
        self._player = threading.Thread(target=self._play_loop, daemon=True)
        self._player.start()
        self.set_time(self.t0)

    # -- scene -------------------------------------------------------------------------------------------
    def _build_scene(self):
        sc = self.server.scene
        sc.set_up_direction("+y")
        # the light travels with the scene's messages, as everything the page draws: viser's default environment
        # map is decoded by the page a while after it connects, so a frame drawn before that (a screenshot, a
        # get_render) would be lit otherwise; a sky-white, ground-brown hemisphere and viser's default lights
        sc.configure_environment_map(None)
        sc.add_light_hemisphere("/light", sky_color=(255, 255, 255), ground_color=(120, 110, 100), intensity=2.5)
        sc.add_grid("/ground", width=60.0, height=60.0, plane="xz", cell_size=0.5, section_size=2.5,
                    position=(0.0, ground_height(self.recordings), 20.0), plane_color=(235, 236, 238),
                    plane_opacity=1.0, shadow_opacity=0.2)
        self.roots, self.frames, self.arrows, self.paths = [], [], [], []
        self.terrains = [terrain_of(r) for r in self.recordings]
        # each recording's terrain moves with it in the side-by-side layout; overlaid, one of equal ones shows
        self.terrain_nodes = []
        for i, (rec, smp) in enumerate(zip(self.recordings, self.samplers)):
            rgb = _rgb255(colour(i))
            root = sc.add_frame(f"/rec{i}", show_axes=False)
            self.roots.append(root)
            self.terrain_nodes.append(self._add_terrain(f"/rec{i}/terrain", self.terrains[i]))
            bodies = []
            for k, b in enumerate(rec.model["bodies"]):
                fr = sc.add_frame(f"/rec{i}/{b['name']}", show_axes=False)
                for n, s in enumerate(b["shapes"]):
                    name = f"/rec{i}/{b['name']}/s{n}"
                    if s["type"] == "box":
                        sc.add_box(name, color=rgb, dimensions=tuple(s["size"]), position=tuple(s["center"]),
                                   flat_shading=False)
                    elif s["type"] == "sphere":
                        sc.add_icosphere(name, radius=float(s["radius"]), color=rgb, position=tuple(s["center"]))
                    else:
                        v, f = _capsule_mesh(s["p1"], s["p2"], float(s["radius"]))
                        sc.add_mesh_simple(name, v, f, color=rgb)
                bodies.append(fr)
            self.frames.append(bodies)
            root_idx = rec.model["root"]
            path = np.asarray(rec.com_world, float)[:, root_idx].copy()
            path[:, 1] = [self.terrains[i].height_at(x, z) + 0.01 for x, z in path[:, [0, 2]]]
            seg = np.stack([path[:-1], path[1:]], axis=1) if len(path) > 1 else np.zeros((1, 2, 3))
            self.paths.append(sc.add_line_segments(f"/rec{i}/com_path", seg.astype(np.float32), rgb, thickness=0.035,
                                                   visible=False))
            # one arrow per foot, hidden while the foot carries nothing (a zero-length arrow has no direction)
            self.arrows.append([sc.add_arrows(f"/rec{i}/grf{side}", np.array([[[0, 0, 0], [0, 0.1, 0]]], np.float32),
                                              (30, 170, 60), shaft_radius=0.025, head_radius=0.05, head_length=0.08,
                                              visible=False) for side in range(2)])
            root_name = rec.model["bodies"][rec.model["root"]]["name"]
            sc.add_label(f"/rec{i}/{root_name}/label", self.labels[i], position=(0.0, 1.0, 0.0))

    def _add_terrain(self, name: str, terrain) -> list:
        """The terrain's pieces under `name`: each box with its pose and full size; each half-space as a slab
        60 m square whose top face is its plane."""
        sc = self.server.scene
        rgb = _rgb255(TERRAIN_RGB)
        nodes = []
        for k, (c, q, size) in enumerate(terrain.boxes):
            nodes.append(sc.add_box(f"{name}/box{k}", color=rgb, dimensions=tuple(float(x) for x in size),
                                    position=tuple(float(x) for x in c), wxyz=tuple(float(x) for x in q)))
        for k, (n, p) in enumerate(terrain.planes):
            n = np.asarray(n, float)
            nodes.append(sc.add_box(f"{name}/plane{k}", color=rgb, dimensions=(60.0, 2.0, 60.0),
                                    position=tuple(np.asarray(p, float) - 1.0 * n),
                                    wxyz=tuple(quat_from_to([0.0, 1.0, 0.0], n))))
        return nodes

    def _offsets(self, layout: str) -> np.ndarray:
        n = len(self.recordings)
        if layout == "overlay":
            return np.zeros((n, 3))
        return np.array([[(i - (n - 1) / 2) * self.spacing, 0.0, 0.0] for i in range(n)])

    # -- gui ---------------------------------------------------------------------------------------------
    def _build_gui(self, layout: str):
        gui = self.server.gui
        step = 1.0 / max(r.hz for r in self.recordings)
        self.slider = gui.add_slider("time (s)", min=round(self.t0, 6), max=round(self.t1, 6), step=step,
                                     initial_value=round(self.t0, 6))
        self.play = gui.add_checkbox("play", False)
        self.speed = gui.add_slider("speed", min=0.1, max=2.0, step=0.1, initial_value=1.0)
        self.layout = gui.add_dropdown("layout", LAYOUTS, initial_value=layout)
        self.show_grf = gui.add_checkbox("contact forces", False)
        self.show_path = gui.add_checkbox("COM path", False)
        self.follow = gui.add_checkbox("follow", True)
        self.info = gui.add_markdown("")
        self.slider.on_update(lambda _: self.set_time(self.slider.value, from_slider=True))
        self.layout.on_update(lambda _: self._apply())
        self.show_grf.on_update(lambda _: self._apply())
        self.show_path.on_update(lambda _: self._apply())
        self._camera_target = None

        @self.server.on_client_connect
        def _(client):
            target = self._centre(self.time)
            with client.atomic():
                # viser moves look_at along with a new position: position first
                client.camera.up_direction = (0.0, 1.0, 0.0)
                client.camera.position = tuple(target + self.camera_offset)
                client.camera.look_at = tuple(target)

        self.server.initial_camera.position = (2.4, 1.5, 2.8)
        self.server.initial_camera.look_at = (0.0, 0.9, 0.0)
        self.server.initial_camera.up = (0.0, 1.0, 0.0)

    def _centre(self, t: float) -> np.ndarray:
        off = self._offsets(self.layout.value)
        roots = [s.at(t).positions[r.model["root"]] + o for s, r, o in zip(self.samplers, self.recordings, off)]
        c = np.mean(roots, axis=0)
        # level with the ground under the pelvis: on a staircase or a slope the camera climbs along
        under = [t.height_at(p[0] - o[0], p[2] - o[2]) for t, p, o in zip(self.terrains, roots, off)]
        c[1] = 0.8 + float(np.mean(under))
        return c

    def _aim(self, client, target: np.ndarray):
        # keep the camera's offset from what it looks at, so orbiting survives the tracking
        cam = client.camera
        offset = np.asarray(cam.position) - np.asarray(cam.look_at)
        if not np.all(np.isfinite(offset)) or np.linalg.norm(offset) < 1e-3:
            offset = self.camera_offset
        with client.atomic():
            cam.position = tuple(target + offset)
            cam.look_at = tuple(target)

    # -- time --------------------------------------------------------------------------------------------
    @property
    def time(self) -> float:
        return self._time

    def set_time(self, t: float, from_slider: bool = False) -> None:
        """Shows every recording at simulated time t (clamped to the recorded span)."""
        t = float(min(max(t, self.t0), self.t1))
        with self._lock:
            self._time = t
            if not from_slider and abs(self.slider.value - t) > 1e-9:
                self.slider.value = round(t, 6)
            self._apply()

    def _apply(self):
        t = self._time
        layout = self.layout.value
        off = self._offsets(layout)
        grf_on, path_on = self.show_grf.value, self.show_path.value
        lines = [f"**t = {t:.2f} s**"]
        with self.server.atomic():
            for i, (smp, rec) in enumerate(zip(self.samplers, self.recordings)):
                f = smp.at(t)
                self.roots[i].position = tuple(off[i])
                shown = layout != "overlay" or all(
                    self.terrains[j].to_dict() != self.terrains[i].to_dict() for j in range(i))
                for node in self.terrain_nodes[i]:
                    if node.visible != shown:
                        node.visible = shown
                for k, fr in enumerate(self.frames[i]):
                    fr.position = tuple(f.positions[k])
                    fr.wxyz = tuple(f.orientations[k])
                self.paths[i].visible = path_on
                feet = {"lFoot", "rFoot"} <= set(smp.names)
                # beside each foot, outwards, so that the leg does not hide it
                left = np.array([np.cos(f.heading), 0.0, -np.sin(f.heading)])
                for side, name in enumerate(("lFoot", "rFoot")):
                    arrow = self.arrows[i][side]
                    on = grf_on and feet and float(np.linalg.norm(f.grf[side])) > 1.0
                    if on:
                        base = f.positions[smp.names.index(name)] + (0.14 if side == 0 else -0.14) * left
                        base[1] = self.terrains[i].height_at(base[0], base[2])
                        arrow.points = np.array([[base, base + 0.0015 * f.grf[side]]], np.float32)
                    arrow.visible = on
                lines.append(f"{self.labels[i]}: step {f.cycle}")
            self.info.content = "  \n".join(lines)
        if self.follow.value:
            target = self._centre(t)
            for client in self.server.get_clients().values():
                self._aim(client, target)
        # every message of this update is on its way to the clients: a frame asked for now shows it
        self.updates += 1

    def _play_loop(self):
        last = time.perf_counter()
        while not self._stop.wait(1 / 30):
            now = time.perf_counter()
            if self.play.value:
                t = self._time + (now - last) * self.speed.value
                if t > self.t1:
                    t = self.t0
                self.set_time(t)
            last = now

    @property
    def url(self) -> str:
        """The page's address: the host asked for and the port the server really listens on."""
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}"

    def close(self) -> None:
        """Stops the player and the server."""
        self._stop.set()
        self._player.join(timeout=2)
        self.server.stop()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _repr_html_(self) -> str:
        return (f'<p>locotest viewer: <a href="{self.url}" target="_blank">{self.url}</a></p>'
                f'<iframe src="{self.url}" width="100%" height="520" style="border:none"></iframe>')


def view(recordings, port: int = 8080, host: str = "127.0.0.1", layout: str = "side", block: bool = False,
         **kwargs) -> Viewer:
    """Serves the viewer for recordings and returns it (in Jupyter it shows inline as an iframe).

    Args:
        recordings: a ``locotest.Recording`` or a list of them.
        port, host: where to serve; a busy port moves on to the next free one (``Viewer.url`` is the real
            address).
        layout: ``"side"`` or ``"overlay"``.
        block: serve until Ctrl-C (the command line's way), then close. The address printed is the real one.
    """
    if not block:
        return Viewer(recordings, host=host, port=port, layout=layout, **kwargs)
    # Ctrl-C only asks to stop: a KeyboardInterrupt raised inside viser's or the viewer's locks would leave them
    # half released ("release unlocked lock"); the main thread stops the server itself. A second Ctrl-C while
    # the page is still being built interrupts that.
    stop = threading.Event()
    state = {"building": True}

    def on_sigint(signum, frame):
        if state["building"] and stop.is_set():
            raise KeyboardInterrupt
        stop.set()

    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, on_sigint) if main else None
    try:
        v = Viewer(recordings, host=host, port=port, layout=layout, **kwargs)
        state["building"] = False
        moved = f"port {v.requested_port} is busy, " if v.requested_port not in (0, v.port) else ""
        print(f"locotest view: {moved}serving on {v.url} (Ctrl-C stops)", flush=True)
        while not stop.wait(1.0):
            pass
        v.close()
        print("locotest view: stopped", flush=True)
    finally:
        if main:
            signal.signal(signal.SIGINT, previous if previous is not None else signal.default_int_handler)
    return v
