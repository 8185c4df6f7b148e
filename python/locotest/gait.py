"""Walk summaries from a recording: steps, distance, speed per step, fall; and the walk plot."""
from __future__ import annotations

from typing import Any

import numpy as np

from .analysis import step_start_times


def summarize(rec, controller=None, fall_time: float | None = None) -> dict[str, Any]:
    """A walk in numbers: distance along +z and over ground, mean speed, steps, per-step speed, fall.

    Args:
        rec: a ``locotest.Recording``.
        controller: the character's ``Controller`` (for the desired speed), or None for a ragdoll.
        fall_time: the time of the fall if the character fell.
    """
    t = rec.time
    root = rec.root_position
    s: dict[str, Any] = {
        "seconds": float(t[-1] - t[0]),
        "distance_z": float(root[-1, 2] - root[0, 2]),
        "path_length": float(np.sum(np.linalg.norm(np.diff(root[:, [0, 2]], axis=0), axis=1))),
        "min_root_height": float(root[:, 1].min()),
        "fell": fall_time is not None,
        "fall_time": fall_time,
    }
    s["mean_speed"] = s["distance_z"] / s["seconds"] if s["seconds"] > 0 else 0.0
    starts = step_start_times(rec)
    z = np.interp(starts, t, root[:, 2])
    s["steps"] = int(rec.cycle[-1]) if len(rec.cycle) else 0
    s["step_times"] = starts
    s["step_speeds"] = np.diff(z) / np.diff(starts) if len(starts) > 1 else np.zeros(0)
    s["step_durations"] = np.diff(starts) if len(starts) > 1 else np.zeros(0)
    s["desired_speed"] = controller.speed if controller is not None else None
    return s


def format_summary(s: dict[str, Any], engine: str, style: str, character: str) -> str:
    lines = [f"{character} / {style} on {engine}: {s['seconds']:.1f} s simulated"]
    if s["fell"]:
        lines.append(f"  FELL at {s['fall_time']:.2f} s (root lowest at {s['min_root_height']:.2f} m)")
    else:
        lines.append(f"  did not fall (root lowest at {s['min_root_height']:.2f} m)")
    lines.append(f"  distance walked along +z: {s['distance_z']:.2f} m (path over ground {s['path_length']:.2f} m)")
    if s["desired_speed"] is not None:
        lines.append(f"  mean speed {s['mean_speed']:.2f} m/s against {s['desired_speed']:.2f} m/s desired")
        lines.append(f"  steps taken: {s['steps']}"
                     + (f", mean step duration {np.mean(s['step_durations']):.3f} s" if len(s['step_durations']) else ""))
    return "\n".join(lines)


def plot_walk(rec, s: dict[str, Any], path, title: str = "") -> None:
    """Saves a two-panel figure: the root path seen from above and the speed of each step."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.2))
    root = rec.root_position
    a.plot(root[:, 0], root[:, 2], lw=1.5)
    a.plot(root[0, 0], root[0, 2], "go", label="start")
    a.plot(root[-1, 0], root[-1, 2], "rs", label="end" + (" (fell)" if s["fell"] else ""))
    a.set_xlabel("x (m, character's left at heading 0)")
    a.set_ylabel("z (m, forward)")
    a.set_title("root path from above")
    a.axis("equal")
    a.legend(loc="best")
    if len(s["step_speeds"]):
        b.plot(np.arange(1, len(s["step_speeds"]) + 1), s["step_speeds"], "o-", label="reached")
        if s["desired_speed"] is not None:
            b.axhline(s["desired_speed"], color="k", ls="--", lw=1, label="desired")
        b.set_xlabel("step")
        b.set_ylabel("forward speed over the step (m/s)")
        b.set_title("speed per step")
        b.legend(loc="best")
    else:
        b.plot(rec.time, root[:, 1])
        b.set_xlabel("time (s)")
        b.set_ylabel("root height (m)")
        b.set_title("root height")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
