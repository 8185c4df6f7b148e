"""Gait analysis on recordings: step segmentation, time alignment, the LocoTest motion distance.

A *step* here is a gait step, one stance phase (the study's "cycle"), never a physics step of dt. Recordings carry, per frame, the count of completed
steps (``cycle``) and the phase within the current step (``phase``); ``cycle + phase`` is a continuous
step clock that aligns two motions step by step, whatever their step durations.
"""
from __future__ import annotations

import numpy as np


def step_clock(rec) -> np.ndarray:
    """(frames,) continuous step clock: completed steps plus the phase of the current step."""
    return np.asarray(rec.cycle, float) + np.asarray(rec.phase, float)


def step_starts(rec) -> np.ndarray:
    """Frame indices where a new step begins (the first frame after each stance change)."""
    return np.nonzero(np.diff(np.asarray(rec.cycle)) > 0)[0] + 1


def step_start_times(rec) -> np.ndarray:
    """(steps,) estimated start time of each completed step k = 1, 2, ..., from the phase clock.

    Each start is back-extrapolated from the first frame of the step by its phase and the frame spacing, so
    a 30 Hz recording still places stance changes to well under a frame.
    """
    t = np.asarray(rec.time)
    clock = step_clock(rec)
    starts = step_starts(rec)
    out = []
    for i in starts:
        # interpolate the clock between the frame before and the first frame of the step
        c0, c1 = clock[i - 1], clock[i]
        k = np.floor(c1)
        if c1 - c0 > 1e-12 and c0 <= k:
            out.append(t[i - 1] + (k - c0) / (c1 - c0) * (t[i] - t[i - 1]))
        else:
            out.append(t[i])
    return np.asarray(out)


def resample_steps(rec, first: int, count: int, frames_per_step: int, field: str = "com_root") -> np.ndarray:
    """Resamples a field over steps [first, first + count) to frames_per_step frames per step.

    Args:
        rec: a recording (needs ``cycle``, ``phase`` and the field).
        first: index of the first step (0 = the first step of the walk).
        count: number of steps.
        frames_per_step: samples per step, at phases 0, 1/n, ..., (n-1)/n.
        field: a per-frame array of the recording, e.g. ``"com_root"`` (frames, bodies, 3).

    Returns:
        (count * frames_per_step, ...) array, linearly interpolated on the step clock.

    Raises:
        ValueError: if the recording does not cover those steps.
    """
    clock = step_clock(rec)
    if len(clock) < 2 or clock[-1] < first + count or clock[0] > first:
        raise ValueError(f"the recording covers steps {clock[0]:.2f} to {clock[-1]:.2f}, "
                         f"not [{first}, {first + count})")
    # the clock must increase; drop frames where it does not (e.g. repeated samples)
    keep = np.concatenate([[True], np.diff(clock) > 0])
    clock = clock[keep]
    data = np.asarray(getattr(rec, field) if not isinstance(rec, dict) else rec[field])[keep]
    grid = first + np.arange(count * frames_per_step) / frames_per_step
    flat = data.reshape(len(data), -1)
    out = np.empty((len(grid), flat.shape[1]))
    for j in range(flat.shape[1]):
        out[:, j] = np.interp(grid, clock, flat[:, j])
    return out.reshape((len(grid),) + data.shape[1:])


# the step duration of the shipped styles' walks (s), to estimate a length where a recording has too few steps
TYPICAL_STEP_DURATION = 0.6


def _seconds_a_step(rec) -> float:
    """A recording's own mean step duration (s), from its step clock; the typical one where it took none."""
    t = np.asarray(rec.time, float)
    clock = step_clock(rec)
    if len(t) >= 2 and clock[-1] - clock[0] >= 1.0:
        return float((t[-1] - t[0]) / (clock[-1] - clock[0]))
    return TYPICAL_STEP_DURATION


def _too_short(function: str, which: str, rec, wanted: str, last_step: float, change: str) -> ValueError:
    """The error of a measure whose recording ends before the steps it reads: what it covers, what it needs,
    about how many seconds that is, and the arguments that change it."""
    t = np.asarray(rec.time, float)
    clock = step_clock(rec)
    covers = f"gait steps {clock[0]:.2f} to {clock[-1]:.2f}" if len(clock) else "no frames"
    span = f" ({t[-1] - t[0]:.1f} s)" if len(t) >= 2 else ""
    dur = _seconds_a_step(rec)
    need = float(t[0] if len(t) else 0.0) + last_step * dur - (float(clock[0]) * dur if len(clock) else 0.0)
    return ValueError(f"{function}: the {which} covers {covers}{span}, not {wanted}: that needs about {need:.1f} s "
                      f"of walk at {dur:.2f} s a step; record longer, or {change}")


def link_distance(a: np.ndarray, b: np.ndarray, height: float) -> float:
    """The study's distance of two aligned motions: sum over frames k and links i of |p_k^i - q_k^i|,
    divided by (frames x links x height).

    Args:
        a, b: (frames, links, 3) positions (m), already aligned frame by frame.
        height: the character height (m).
    """
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.shape != b.shape or a.ndim != 3 or a.shape[2] != 3:
        raise ValueError(f"expected two (frames, links, 3) arrays of one shape, got {a.shape} and {b.shape}")
    if not height > 0:
        raise ValueError(f"height must be positive, got {height}")
    n, l = a.shape[0], a.shape[1]
    return float(np.sum(np.linalg.norm(a - b, axis=2)) / (n * l * height))


def motion_distance(rec, reference, first_step: int = 5, steps: int = 10, hz: float = 30.0,
                    bodies: list[int] | None = None, height: float | None = None) -> float:
    """LocoTest's motion deviation of ``rec`` against ``reference``.

    Every link's centre of mass in the character root frame (pelvis position, heading rotation), over
    ``steps`` steps from step ``first_step``, time-aligned step by step (each step resampled at ``hz``
    times the reference's mean step duration), normalised by the character height.

    The defaults read gait steps 5 to 14 (ten steps from step 5, counted from 0): both recordings must reach
    step 15, about 9 s of the shipped styles' walks.

    Args:
        rec, reference: recordings of the same character (``com_root`` arrays).
        first_step, steps: the compared gait steps, ``first_step`` .. ``first_step + steps - 1`` (from 0).
        bodies: indices of the links to compare (default all), e.g. the feet only.
        height: the normalising height (default the recording's character height).

    Raises:
        ValueError: a recording that does not cover the compared steps (the message says about how long a
            walk they need, and that ``first_step=`` and ``steps=`` change it), or no height.
    """
    if isinstance(first_step, bool) or not isinstance(first_step, (int, np.integer)) or first_step < 0:
        raise ValueError(f"motion_distance: first_step must be a whole number >= 0, got {first_step!r}")
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
        raise ValueError(f"motion_distance: steps must be a whole number >= 1, got {steps!r}")
    last = first_step + steps
    for which, r in (("recording", rec), ("reference", reference)):
        clock = step_clock(r)
        if len(clock) < 2 or clock[-1] < last or clock[0] > first_step:
            raise _too_short("motion_distance", which, r, f"gait steps {first_step} to {last - 1} "
                             f"(first_step={first_step}, steps={steps}; the clock must reach {last})", last,
                             "lower first_step= or steps=")
    starts = step_start_times(reference)
    durations = np.diff(starts)
    sel = durations[max(0, first_step - 1): first_step - 1 + steps]
    mean_dur = float(np.mean(sel)) if len(sel) else 0.6
    frames_per_step = max(2, int(round(mean_dur * hz)))
    a = resample_steps(rec, first_step, steps, frames_per_step)
    b = resample_steps(reference, first_step, steps, frames_per_step)
    if bodies is not None:
        a, b = a[:, bodies], b[:, bodies]
    h = height if height is not None else getattr(reference, "height", None)
    if h is None:
        raise ValueError("height is required when the recording does not carry one")
    return link_distance(a, b, h)


# gait steps over which "mean speed" and "mean step duration" are measured, everywhere in the project: the
# original's outcomes were measured over them, and they skip the start-up steps
SPEED_STEPS = (5, 25)


def _step_span(function: str, rec, first_step: int, last_step: int) -> tuple[float, float]:
    """The start times of gait steps first_step and last_step (step 0 starts at the first frame of a recording
    made from the walk's start); a recording with fewer steps is a ValueError that says how long it must be."""
    for name, v in (("first_step", first_step), ("last_step", last_step)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
            raise ValueError(f"{function}: {name} must be a whole number >= 0, got {v!r}")
    if not last_step > first_step:
        raise ValueError(f"{function}: last_step must be above first_step, got first_step={first_step}, "
                         f"last_step={last_step}")
    times = step_start_times(rec)  # times[k-1] is the start of step k
    if len(times) < last_step:
        raise _too_short(function, "recording", rec, f"the start of gait step {last_step} (it has {len(times)} "
                         f"completed steps; steps {first_step}-{last_step}: first_step={first_step}, "
                         f"last_step={last_step})", last_step + 0.05, "pass a smaller last_step= (and first_step=)")

    def start(k):
        if k >= 1:
            return float(times[k - 1])
        if step_clock(rec)[0] > 0:
            raise ValueError(f"{function}: first_step=0 needs a recording from the walk's start (its clock starts "
                             f"at {step_clock(rec)[0]:.2f}); pass first_step >= 1")
        return float(np.asarray(rec.time)[0])
    return start(first_step), start(last_step)


def mean_speed(rec, first_step: int = SPEED_STEPS[0], last_step: int = SPEED_STEPS[1]) -> float:
    """Mean forward speed (m/s): root displacement along +z from the start of gait step ``first_step`` to
    the start of gait step ``last_step``, divided by the time between them (the measure of the original's
    outcomes; the project's one "mean speed").

    The defaults need the start of step 25: about 15 s of the shipped styles' walks. A shorter recording is a
    ValueError that says so and that ``last_step=`` (and ``first_step=``) change it."""
    t0, t1 = _step_span("mean_speed", rec, first_step, last_step)
    z = np.interp([t0, t1], rec.time, rec.root_position[:, 2])
    return float((z[1] - z[0]) / (t1 - t0))


def mean_step_duration(rec, first_step: int = SPEED_STEPS[0], last_step: int = SPEED_STEPS[1]) -> float:
    """Mean duration (s) of steps first_step .. last_step - 1 (the defaults need about 15 s of walk, as
    :func:`mean_speed`)."""
    t0, t1 = _step_span("mean_step_duration", rec, first_step, last_step)
    return float((t1 - t0) / (last_step - first_step))


def steps_distance(rec, steps_a: tuple[int, int], steps_b: tuple[int, int], hz: float = 30.0,
                   bodies: list[int] | None = None) -> float:
    """Distance (the study's, / height) between two runs of consecutive steps of one recording, e.g. the
    steps 10/11 just after a push against the steps 8/9 before it. Both runs must have the same length and
    should start on the same stance (steps of the same parity)."""
    (a0, a1), (b0, b1) = steps_a, steps_b
    n = a1 - a0 + 1
    if n != b1 - b0 + 1 or n < 1:
        raise ValueError(f"step ranges {steps_a} and {steps_b} must have the same positive length")
    times = step_start_times(rec)
    dur = float(np.mean(np.diff(times[max(0, b0 - 1): b1 + 1]))) if len(times) > b1 else 0.6
    fps = max(2, int(round(dur * hz)))
    a = resample_steps(rec, a0, n, fps)
    b = resample_steps(rec, b0, n, fps)
    if bodies is not None:
        a, b = a[:, bodies], b[:, bodies]
    return link_distance(a, b, rec.height)


def gait_measures(rec, body_names: list[str] | None = None, contact_force: float = 20.0):
    """Per-step gait measures as a table (pandas): one row per completed step k = 0, 1, ...

    Columns: ``step``, ``stance`` ("left"/"right"), ``start`` (s), ``duration`` (s), ``speed`` (root
    displacement over the step along the heading / duration, m/s), ``step_length`` (distance along the heading
    between the stance foot of this step and that of the previous one, m), ``step_width`` (the same across the
    heading, m), ``duty_factor`` (fraction of the step during which the stance foot carries more than
    ``contact_force`` N).

    Args:
        rec: a recording with ``com_world``, ``grf``, ``stance``, ``cycle``, ``phase``, ``heading``.
        body_names: the bodies of the recording (default ``rec.body_names``); must hold lFoot and rFoot.
    """
    import pandas as pd
    names = list(body_names if body_names is not None else rec.body_names)
    feet = (names.index("lFoot"), names.index("rFoot"))
    t = np.asarray(rec.time)
    starts = np.concatenate([[t[0]], step_start_times(rec)])
    com = np.asarray(rec.com_world)
    root = np.asarray(rec.root_position)
    heading = np.asarray(rec.heading)
    fy = np.asarray(rec.grf)[:, :, 1]
    stance = np.asarray(rec.stance)
    rows, prev_foot = [], None
    for k in range(len(starts) - 1):
        t0, t1 = starts[k], starts[k + 1]
        inside = (t >= t0) & (t < t1)
        if inside.sum() < 2:
            continue
        side = int(np.round(np.median(stance[inside])))
        i_mid = np.nonzero(inside)[0][inside.sum() // 2]
        psi = heading[i_mid]
        fwd, left = np.array([np.sin(psi), 0.0, np.cos(psi)]), np.array([np.cos(psi), 0.0, -np.sin(psi)])
        foot = com[i_mid, feet[side]]
        r0 = np.array([np.interp(t0, t, root[:, j]) for j in range(3)])
        r1 = np.array([np.interp(t1, t, root[:, j]) for j in range(3)])
        row = dict(step=k, stance="left" if side == 0 else "right", start=t0, duration=t1 - t0,
                   speed=float((r1 - r0) @ fwd / (t1 - t0)),
                   duty_factor=float(np.mean(fy[inside, side] > contact_force)))
        if prev_foot is not None:
            d = foot - prev_foot
            row["step_length"] = float(d @ fwd)
            row["step_width"] = float(abs(d @ left))
        else:
            row["step_length"] = row["step_width"] = float("nan")
        prev_foot = foot
        rows.append(row)
    return pd.DataFrame(rows, columns=["step", "stance", "start", "duration", "speed", "step_length", "step_width",
                                       "duty_factor"])


def joint_curve(rec, joint: str, coordinate: int = 0, per: str = "step", first_step: int = 5, count: int = 10,
                frames: int = 50, joint_names: list[str] | None = None) -> np.ndarray:
    """A joint coordinate over the normalised step (``per="step"``) or stride (two steps from a left stance,
    ``per="stride"``): an array (count, frames), one curve per step or stride, at phases 0, 1/frames, ..."""
    names = list(joint_names if joint_names is not None else rec.joint_names)
    j = names.index(joint)
    if per == "step":
        a = resample_steps(rec, first_step, count, frames, field="joint_angles")[:, j, coordinate]
        return a.reshape(count, frames)
    if per == "stride":
        first = first_step + (first_step % 2)
        per_step = frames // 2
        a = resample_steps(rec, first, 2 * count, per_step, field="joint_angles")[:, j, coordinate]
        return a.reshape(count, 2 * per_step)
    raise ValueError(f"per must be 'step' or 'stride', got {per!r}")
