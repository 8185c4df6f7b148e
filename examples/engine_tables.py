"""The per-engine tables of docs/engines.md: every style on both characters, 20 s on each engine beside ode
(walks or falls, gait steps, speed and step duration over steps 5-25, distance to the ode walk), the MuJoCo
contact-mass sweep and the Bullet friction that outlives its normal impulse.

    .venv/bin/python examples/engine_tables.py                    # mujoco and bullet, a few minutes
    .venv/bin/python examples/engine_tables.py --engines mujoco
"""
import argparse
import math

import numpy as np

import locotest
from locotest import experiments as ex
from locotest.experiments.jobs import distance, run_walk, walk_config

GRAVITY = 9.81


def num(v, spec):
    """Markdown cell: empty for NaN, a true minus sign for negatives."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return ""
    return format(v, spec).replace("-", "\u2212")


def style_table(engine):
    print(f"| character | style | {engine} | gait steps | speed (m/s) | step (s) | ode speed | distance to ode |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for ch in ("instant", "bipv3"):
        t = ex.style_outcomes(ch, engines=["ode", engine], seconds=20.0)
        for s in ex.STUDY_STYLES:
            r = t[(t.engine == engine) & (t["style"] == s)].iloc[0]
            o = t[(t.engine == "ode") & (t["style"] == s)].iloc[0]
            outcome = "walks" if r.walks else f"falls at {r.fall_time:.2f} s"
            ode_speed = num(o.speed, ".3f") if o.walks else "(falls)"
            cells = [ch, s, outcome, str(r.gait_steps), num(r.speed, ".3f") if r.walks else "",
                     num(r.step_duration, ".3f") if r.walks else "", ode_speed, num(r.distance, ".4f") if r.walks else ""]
            print(("| " + " | ".join(cells) + " |").replace("|  |", "| |").replace("|  |", "| |"))
    print()


def mujoco_contact_mass():
    """Distance to ode of three instant styles for MuJoCo's contact_mass option."""
    print("MuJoCo contact_mass (kg): distance to ode of instant normal, sneak, wire (20 s)")
    refs = {s: run_walk(walk_config("ode", "instant", s, 20.0)) for s in ("normal", "sneak", "wire")}
    for m in (2.0, 5.0, 10.0, 20.0):
        cells = []
        for s, ref in refs.items():
            r = run_walk(walk_config("mujoco", "instant", s, 20.0, options={"contact_mass": m}))
            cells.append("falls" if r["fell"] else f"{distance(r, ref):.3f}")
        print(f"  {m:4.0f} kg: " + ", ".join(cells))
    print()


def bullet_orphan_friction(character="instant", style="normal", seconds=20.0):
    """Friction Bullet reports on contact points whose normal force is zero, as a share of the weight."""
    w = locotest.World("bullet")
    c = w.add_character(character, controller=style)
    weight = float(np.sum(w.body_masses(c))) * GRAVITY
    shares = []
    for _ in range(int(round(seconds / w.dt))):
        w.step(1)
        ct = w.contacts(c)
        f = np.asarray(ct["force"]).reshape(-1, 3)
        orphan = f[f[:, 1] <= 0.0]
        shares.append(float(np.sum(np.hypot(orphan[:, 0], orphan[:, 2]))) / weight)
    shares = np.asarray(shares)
    print(f"Bullet, {character} {style}, {seconds:.0f} s: friction on points without normal force "
          f"{100 * shares.mean():.1f} % of the weight on average, {100 * shares.max():.0f} % at most")
    print()


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--engines", default="mujoco,bullet")
    a = p.parse_args()
    engines = [e for e in a.engines.split(",") if e]
    for e in engines:
        style_table(e)
    if "mujoco" in engines:
        mujoco_contact_mass()
    if "bullet" in engines:
        bullet_orphan_friction()


if __name__ == "__main__":
    main()
