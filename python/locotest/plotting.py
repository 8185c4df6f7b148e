"""Figures of walks and tables (matplotlib). Each function draws on an axis (or makes a figure) and
returns the figure; ``save(fig, path)`` writes it. Inputs are recordings (live or stored) keyed by a label,
usually the engine name."""
from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

from . import analysis


def _plt():
    import matplotlib
    if matplotlib.get_backend().lower() not in ("agg", "module://matplotlib_inline.backend_inline"):
        try:
            matplotlib.use("Agg")
        except Exception:
            pass
    import matplotlib.pyplot as plt
    return plt


def save(fig, path, dpi: int = 110) -> None:
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    _plt().close(fig)


def root_paths(recs: Mapping[str, object], title: str = "root path from above"):
    """The root's path seen from above, one line per recording."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5, 6))
    for label, r in recs.items():
        p = np.asarray(r.root_position)
        ax.plot(p[:, 0], p[:, 2], label=label, lw=1.4)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m, forward)")
    ax.set_title(title)
    ax.axis("equal")
    ax.legend()
    return fig


def link_trajectories(recs: Mapping[str, object], body_names: Sequence[str], bodies: Sequence[str] = ("lFoot", "rFoot", "head"),
                      first_step: int = 5, steps: int = 4, frames_per_step: int = 30):
    """Per-link COM in the character root frame over a few aligned steps: forward (z) and height (y)."""
    plt = _plt()
    fig, axes = plt.subplots(2, len(bodies), figsize=(4 * len(bodies), 5.5), sharex=True, squeeze=False)
    x = first_step + np.arange(steps * frames_per_step) / frames_per_step
    for label, r in recs.items():
        try:
            a = analysis.resample_steps(r, first_step, steps, frames_per_step)
        except ValueError:
            continue
        for j, b in enumerate(bodies):
            i = list(body_names).index(b)
            axes[0, j].plot(x, a[:, i, 2], label=label)
            axes[1, j].plot(x, a[:, i, 1], label=label)
    for j, b in enumerate(bodies):
        axes[0, j].set_title(b)
        axes[0, j].set_ylabel("forward, root frame (m)")
        axes[1, j].set_ylabel("height, root frame (m)")
        axes[1, j].set_xlabel("step clock (steps)")
    axes[0, 0].legend()
    fig.suptitle("link centres of mass in the character root frame, time-aligned by step")
    fig.tight_layout()
    return fig


def joint_curves(recs: Mapping[str, object], joint_names: Sequence[str],
                 joints: Sequence[tuple[str, int]] = (("lHip", 0), ("lKnee", 0), ("lAnkle", 1)),
                 first_step: int = 6, strides: int = 4, frames_per_step: int = 40):
    """Joint angles over the normalised stride (two steps, from a left stance), mean and spread per recording."""
    plt = _plt()
    fig, axes = plt.subplots(1, len(joints), figsize=(4.2 * len(joints), 3.6), squeeze=False)
    first = first_step + (first_step % 2)  # a left-stance step: a stride starts on the left foot
    u = np.arange(2 * frames_per_step) / (2 * frames_per_step)
    for label, r in recs.items():
        try:
            a = analysis.resample_steps(r, first, 2 * strides, frames_per_step, field="joint_angles")
        except (ValueError, KeyError, AttributeError):
            continue
        for k, (jn, coord) in enumerate(joints):
            j = list(joint_names).index(jn)
            curves = a[:, j, coord].reshape(strides, 2 * frames_per_step)
            m, sd = curves.mean(0), curves.std(0)
            line, = axes[0, k].plot(u, m, label=label)
            axes[0, k].fill_between(u, m - sd, m + sd, color=line.get_color(), alpha=0.2)
    for k, (jn, coord) in enumerate(joints):
        axes[0, k].set_title(f"{jn} coordinate {coord}")
        axes[0, k].set_xlabel("stride (0 = left stance starts)")
        axes[0, k].set_ylabel("angle (rad)")
    axes[0, 0].legend()
    fig.tight_layout()
    return fig


def gait_diagram(recs: Mapping[str, object], threshold: float = 20.0, seconds: float | None = 6.0):
    """Foot contact over time (vertical ground force above ``threshold`` N), one band pair per recording."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(10, 0.8 + 0.7 * len(recs)))
    ticks, labels = [], []
    for row, (label, r) in enumerate(recs.items()):
        t = np.asarray(r.time)
        fy = np.asarray(r.grf)[:, :, 1]
        keep = t <= (t[0] + seconds) if seconds else np.ones_like(t, bool)
        for side, name in ((0, "L"), (1, "R")):
            y = row * 3 + side
            on = fy[keep, side] > threshold
            ax.fill_between(t[keep], y, y + 0.8, where=on, step="mid", color=("C0" if side == 0 else "C1"))
            ticks.append(y + 0.4)
            labels.append(f"{label} {name}")
    ax.set_yticks(ticks)
    ax.set_yticklabels(labels)
    ax.set_xlabel("time (s)")
    ax.set_title("gait diagram: foot on the ground")
    fig.tight_layout()
    return fig


def deviation_heatmap(table, title: str = "motion distance to ODE (study's Table 5)"):
    """A style x engine heat map of a deviation table (log colour scale)."""
    plt = _plt()
    from matplotlib.colors import LogNorm
    data = table.to_numpy(dtype=float)
    fig, ax = plt.subplots(figsize=(1.6 + 1.3 * data.shape[1], 0.8 + 0.45 * data.shape[0]))
    finite = data[np.isfinite(data) & (data > 0)]
    norm = LogNorm(vmin=max(finite.min(), 1e-6), vmax=max(finite.max(), 1e-5)) if len(finite) else None
    im = ax.imshow(np.where(np.isfinite(data) & (data > 0), data, np.nan), cmap="viridis", norm=norm, aspect="auto")
    for (i, j), v in np.ndenumerate(data):
        ax.text(j, i, "fell" if not np.isfinite(v) else f"{v:.1e}", ha="center", va="center",
                color="w" if np.isfinite(v) else "k", fontsize=8)
    ax.set_xticks(range(data.shape[1]))
    ax.set_xticklabels(table.columns)
    ax.set_yticks(range(data.shape[0]))
    ax.set_yticklabels(table.index)
    fig.colorbar(im, ax=ax)
    ax.set_title(title)
    fig.tight_layout()
    return fig


def _quat_matrix(q):
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def draw_character(ax, shapes, positions, orientations, color="C0", x_offset=0.0, forward_origin=0.0):
    """Side view (z forward to the right, y up) of a character drawn from its real collision shapes."""
    from matplotlib.patches import Circle, Polygon
    for body_shapes, p, q in zip(shapes, positions, orientations):
        R = _quat_matrix(q)
        for s in body_shapes:
            if s["type"] == "capsule":
                # the projection of a capsule: a band of its radius between two end discs
                a = p + R @ np.asarray(s["p1"])
                b = p + R @ np.asarray(s["p2"])
                a2 = np.array([a[2] - forward_origin + x_offset, a[1]])
                b2 = np.array([b[2] - forward_origin + x_offset, b[1]])
                r = s["radius"]
                d = b2 - a2
                n = np.array([-d[1], d[0]]) / (np.linalg.norm(d) + 1e-12) * r
                ax.add_patch(Polygon([a2 + n, b2 + n, b2 - n, a2 - n], closed=True, color=color, alpha=0.85, lw=0))
                ax.add_patch(Circle(tuple(a2), r, color=color, alpha=0.85, lw=0))
                ax.add_patch(Circle(tuple(b2), r, color=color, alpha=0.85, lw=0))
            elif s["type"] == "sphere":
                c = p + R @ np.asarray(s["center"])
                ax.add_patch(Circle((c[2] - forward_origin + x_offset, c[1]), s["radius"], color=color, alpha=0.85))
            else:
                c, h = np.asarray(s["center"]), 0.5 * np.asarray(s["size"])
                corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h + c
                w = (R @ corners.T).T + p
                pts = w[:, [2, 1]] - [forward_origin - x_offset, 0]
                hull = _hull(pts)
                ax.add_patch(Polygon(pts[hull], closed=True, color=color, alpha=0.85))


def _hull(pts):
    """Indices of the convex hull of 2-D points (monotone chain)."""
    order = sorted(range(len(pts)), key=lambda i: (pts[i][0], pts[i][1]))

    def cross(o, a, b):
        return (pts[a][0] - pts[o][0]) * (pts[b][1] - pts[o][1]) - (pts[a][1] - pts[o][1]) * (pts[b][0] - pts[o][0])
    lower, upper = [], []
    for i in order:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], i) <= 0:
            lower.pop()
        lower.append(i)
    for i in reversed(order):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], i) <= 0:
            upper.pop()
        upper.append(i)
    return lower[:-1] + upper[:-1]


# the colour of terrain pieces in side views (the videos' and the viewer's grey)
TERRAIN_COLOUR = "0.62"


def _clip_between(pts: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """A convex polygon (k, 2) cut to lo <= x <= hi (Sutherland-Hodgman against the two vertical lines)."""
    for inside, cut in ((lambda q: q[0] >= lo, lo), (lambda q: q[0] <= hi, hi)):
        out = []
        for a, b in zip(pts, np.roll(pts, -1, axis=0)):
            if inside(a):
                out.append(a)
            if inside(a) != inside(b):
                u = (cut - a[0]) / (b[0] - a[0])
                out.append(a + u * (b - a))
        pts = np.array(out).reshape(-1, 2)
        if not len(pts):
            break
    return pts


def draw_terrain(ax, terrain, x: float, x_offset: float = 0.0, forward_origin: float = 0.0,
                 half_width: float = 0.6, bottom: float = -10.0, color: str = TERRAIN_COLOUR) -> list:
    """Side view (z forward to the right, y up) of a terrain's pieces, as :func:`draw_character` draws a
    character: each box with its pose and full size (the hull of its corners), each solid half-space cut at
    the lateral position ``x`` (m) and filled down to ``bottom``; everything cut to ``half_width`` (m) either
    side of ``x_offset``, a snapshot's window. Returns the patches drawn."""
    from matplotlib.patches import Polygon
    shift = np.array([forward_origin - x_offset, 0.0])
    shapes = []
    for c, q, size in terrain.boxes:
        h = 0.5 * np.asarray(size, float)
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h
        w = (_quat_matrix(np.asarray(q, float)) @ corners.T).T + np.asarray(c, float)
        pts = w[:, [2, 1]] - shift
        shapes.append(pts[_hull(pts)])
    z = np.linspace(forward_origin - half_width, forward_origin + half_width, 2)
    for n, p in terrain.planes:
        n, p = np.asarray(n, float), np.asarray(p, float)
        if abs(n[1]) < 1e-9:
            continue  # a vertical wall has no top to draw in a side view
        # n . (x, y, z) = n . p at this x: the plane's top line over the window, the solid below it
        y = (n @ p - n[0] * x - n[2] * z) / n[1]
        top = np.c_[z - forward_origin + x_offset, y]
        shapes.append(np.array([*top, (top[-1, 0], bottom), (top[0, 0], bottom)]))
    patches = []
    for pts in shapes:
        cut = _clip_between(pts, x_offset - half_width, x_offset + half_width)
        if len(cut) >= 3:
            patches.append(ax.add_patch(Polygon(cut, closed=True, color=color, lw=0)))
    return patches


def snapshots(results: Mapping[str, dict], times: Sequence[float] = (2.0, 2.3, 2.6, 2.9, 3.2)):
    """The study's Fig. 2: the character at the same instants on each engine, side by side (side view),
    drawn from its collision shapes, on the terrain it walked on (its pieces with their sizes and poses, the
    ground plane at its height). ``results`` maps a label to a walk result of
    :func:`locotest.experiments.run_walk` (it carries the shapes, the recording and the terrain)."""
    from .terrain import Terrain
    plt = _plt()
    n = len(results)
    fig, axes = plt.subplots(n, 1, figsize=(2.0 * len(times) + 1, 2.6 * n), squeeze=False)
    for row, (label, r) in enumerate(results.items()):
        ax = axes[row, 0]
        rec = r["recording"]
        terrain = Terrain() if r.get("terrain") is None else Terrain.from_dict(r["terrain"])
        ground = terrain.ground_height
        t = np.asarray(rec["time"])
        low, high = -0.2, 1.9
        for k, tk in enumerate(times):
            i = int(np.argmin(np.abs(t - tk)))
            pos = np.asarray(rec["com_world"])[i]
            ori = np.asarray(rec["orientations"])[i]
            draw_terrain(ax, terrain, x=float(pos[0, 0]), x_offset=1.2 * k, forward_origin=pos[0, 2],
                         bottom=min(ground, float(pos[:, 1].min())) - 1.0)
            draw_character(ax, r["shapes"], pos, ori, color=f"C{row}", x_offset=1.2 * k, forward_origin=pos[0, 2])
            ax.text(1.2 * k, ground - 0.12, f"t = {t[i]:.2f} s", ha="center", fontsize=8)
            low, high = min(low, ground - 0.2), max(high, float(pos[:, 1].max()) + 0.25)
        ax.axhline(ground, color="k", lw=0.8)
        ax.set_aspect("equal")
        ax.set_xlim(-0.6, 1.2 * (len(times) - 1) + 0.6)
        ax.set_ylim(low, high)
        ax.set_ylabel(label)
        ax.set_xticks([])
    fig.suptitle("side view at the same instants (forward to the right, each snapshot centred on the pelvis)")
    fig.tight_layout()
    return fig
