"""Walk summaries from a recording: steps, distance, speed per step, fall; and the walk plot."""
from __future__ import annotations

from typing import Any

import numpy as np

from .analysis import SPEED_STEPS, mean_speed, step_start_times


def summarize(rec, controller=None, fall_time: float | None = None, physics_steps: int | None = None) -> dict[str, Any]:
    """A walk in numbers: distance along +z and over ground, mean speed, gait steps, per-step speed, fall.

    ``mean_speed`` is :func:`locotest.analysis.mean_speed`, the one definition of the project: the root's
    displacement along +z over gait steps 5-25 over the time they took (NaN when the walk has fewer
    steps). ``gait_steps`` counts stance phases; ``physics_steps`` the engine's steps of dt, when given.

    Args:
        rec: a ``locotest.Recording``.
        controller: the character's ``Controller`` (for the desired speed), or None for a ragdoll.
        fall_time: the time of the fall if the character fell.
        physics_steps: the physics steps the run took (``RunResult.physics_steps``), or None.
    """
    t = rec.time
    root = rec.root_position
    s: dict[str, Any] = {
        "seconds": float(t[-1] - t[0]),
        "physics_steps": physics_steps,
        "distance_z": float(root[-1, 2] - root[0, 2]),
        "path_length": float(np.sum(np.linalg.norm(np.diff(root[:, [0, 2]], axis=0), axis=1))),
        "min_root_height": float(root[:, 1].min()),
        "fell": fall_time is not None,
        "fall_time": fall_time,
    }
    s["speed_steps"] = SPEED_STEPS
    try:
        s["mean_speed"] = mean_speed(rec, *SPEED_STEPS)
    except ValueError:
        s["mean_speed"] = float("nan")
    starts = step_start_times(rec)
    z = np.interp(starts, t, root[:, 2])
    s["gait_steps"] = int(rec.cycle[-1]) if len(rec.cycle) else 0
    s["step_times"] = starts
    s["step_speeds"] = np.diff(z) / np.diff(starts) if len(starts) > 1 else np.zeros(0)
    s["step_durations"] = np.diff(starts) if len(starts) > 1 else np.zeros(0)
    s["desired_speed"] = controller.speed if controller is not None else None
    return s


def format_summary(s: dict[str, Any], engine: str, style: str, character: str) -> str:
    physics = f" ({s['physics_steps']:,} physics steps)" if s.get("physics_steps") is not None else ""
    lines = [f"{character} / {style} on {engine}: {s['seconds']:.1f} s simulated{physics}"]
    if s["fell"]:
        lines.append(f"  FELL at {s['fall_time']:.2f} s (root lowest at {s['min_root_height']:.2f} m)")
    else:
        lines.append(f"  did not fall (root lowest at {s['min_root_height']:.2f} m)")
    lines.append(f"  distance walked along +z: {s['distance_z']:.2f} m (path over ground {s['path_length']:.2f} m)")
    if s["desired_speed"] is not None:
        first, last = s["speed_steps"]
        if np.isfinite(s["mean_speed"]):
            lines.append(f"  mean speed over steps {first}-{last}: {s['mean_speed']:.2f} m/s "
                         f"against {s['desired_speed']:.2f} m/s desired")
        else:
            lines.append(f"  mean speed over steps {first}-{last}: not reached ({s['gait_steps']} steps taken)")
        lines.append(f"  gait steps taken: {s['gait_steps']}"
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
