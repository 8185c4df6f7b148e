"""Our ODE walks beside the original implementation's, style by style (the closing table of the
controller work). Runs 30 s walks of the nine styles on both characters with ode and ode-quick.

    .venv/bin/python examples/original_comparison.py            # prints a Markdown table
"""
import math

from locotest import data, experiments as ex

ORIGINAL = data.original()


def fmt(v, spec):
    return "–" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, spec)


def main():
    print("| character | style | ode: walks (gait steps in 30 s) | speed ours / original (m/s) | step duration ours / original (s) "
          "| ode-quick walks | distance ode-quick vs ode, ours / original |")
    print("|---|---|---|---|---|---|---|")
    for ch in ("instant", "bipv3"):
        t = ex.style_outcomes(ch, engines=["ode", "ode-quick"], seconds=30.0)
        for s in ex.STUDY_STYLES:
            o = ORIGINAL["styles"][ch][s]
            a = t[(t.engine == "ode") & (t["style"] == s)].iloc[0]
            q = t[(t.engine == "ode-quick") & (t["style"] == s)].iloc[0]
            walk = f"walks ({a.gait_steps})" if a.walks else f"falls at {a.fall_time:.2f} s ({a.gait_steps})"
            owalk = f"walks ({o['steps_30s']})" if o["walks"] else f"falls at {o['fall_time']} s ({o['steps_30s']})"
            qwalk = "walks" if q.walks else f"falls at {q.fall_time:.2f} s"
            oq = "walks" if o["quick_walks"] else f"falls at {o['quick_fall_time']} s"
            print(f"| {ch} | {s} | {walk} / {owalk} | {fmt(a.speed, '.2f')} / {fmt(o.get('speed'), '.2f')} "
                  f"| {fmt(a.step_duration, '.3f')} / {fmt(o.get('step_duration'), '.3f')} | {qwalk} / {oq} "
                  f"| {fmt(q.distance, '.1e')} / {fmt(o.get('distance_quick'), '.1e')} |")


if __name__ == "__main__":
    main()
