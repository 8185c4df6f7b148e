"""The PD hold at game-rate steps, explicit against each engine's implicit joint drive (pd="engine").

A figure held by its root without gravity, its joints held at the identity pose (30 rad/s, damping ratio 1),
is knocked by three pushes for 0.1 s; printed per engine and dt: the largest joint angle at the end of the
pushes and 1.5 s later (or the error the step ended in). docs/engines.md ("Implicit joint drives").

    .venv/bin/python tools/hold_rates.py                  # every engine with a drive
    .venv/bin/python tools/hold_rates.py ode mujoco       # these engines
"""
from __future__ import annotations

import sys

import numpy as np

import locotest

STEPS = [0.0005, 0.00417, 0.00833, 0.0167]
PUSHES = [("lLowerLeg", (0, 0, 80)), ("rLowerArm", (0, 0, -40)), ("head", (30, 0, 0))]


def hold(engine: str, dt: float, pd: str) -> str:
    try:
        w = locotest.World(engine=engine, dt=dt, gravity=0.0)
        c = w.add_character("instant", position=(0, 2.0, 0), start="identity")
        w.fix_root(c)
        w.hold_pose(c, frequency=30.0, damping_ratio=1.0, pd=pd)
        for body, force in PUSHES:
            w.push(c, body, force=force, duration=0.1)
        w.step(int(round(0.1 / dt)))
        peak = np.abs(w.joint_angles(c)).max()
        w.step(int(round(1.5 / dt)))
        return f"{pd}: peak {peak:.3f} rad, after 1.5 s {np.abs(w.joint_angles(c)).max():.4f} rad"
    except locotest.SimulationDivergedError:
        return f"{pd}: diverged"


def main(argv: list[str]) -> int:
    known = locotest.engines()
    bad = [e for e in argv if e not in known]
    if bad:
        print(f"usage: hold_rates.py [ENGINE ...]; unknown engine {bad[0]!r} (known: {', '.join(known)})",
              file=sys.stderr)
        return 2
    engines = argv or [e for e in known if locotest.World(engine=e).joint_drive]
    for engine in engines:
        for dt in STEPS:
            modes = ["explicit", "engine"] if locotest.World(engine=engine).joint_drive else ["explicit"]
            print(f"{engine:19s} dt = {dt * 1000:5.2f} ms   " + "  |  ".join(hold(engine, dt, pd) for pd in modes),
                  flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
