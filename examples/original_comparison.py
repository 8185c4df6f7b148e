"""Our ODE walks beside the original implementation's, style by style. Runs 30 s walks of the nine styles on
both characters with ode and ode-quick, prints a Markdown table and writes it into the
``original-comparison`` section of docs/results.md (stamped with the build and the machine).

    .venv/bin/python examples/original_comparison.py                 # about a minute on two cores
    .venv/bin/python examples/original_comparison.py --results ''    # print only
"""
import argparse
import math
from pathlib import Path

import locotest
from locotest import data, experiments as ex
from locotest.analysis import SPEED_STEPS
from locotest.results import machine, stamp, write_section

ORIGINAL = data.original()
RESULTS = Path(__file__).resolve().parents[1] / "docs" / "results.md"


def fmt(v, spec):
    return "–" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, spec)


def table() -> list[str]:
    first, last = SPEED_STEPS
    lines = ["| character | style | ode: walks (gait steps in 30 s) | mean speed ours / original (m/s) "
             "| step duration ours / original (s) | ode-quick walks | distance ode-quick vs ode, ours / original |",
             "|---|---|---|---|---|---|---|"]
    for ch in ("instant", "bipv3"):
        t = ex.style_outcomes(ch, engines=["ode", "ode-quick"], seconds=30.0, first_step=first, last_step=last)
        for s in ex.STUDY_STYLES:
            o = ORIGINAL["styles"][ch][s]
            a = t[(t.engine == "ode") & (t["style"] == s)].iloc[0]
            q = t[(t.engine == "ode-quick") & (t["style"] == s)].iloc[0]
            walk = f"walks ({a.gait_steps})" if a.walks else f"falls at {a.fall_time:.2f} s ({a.gait_steps})"
            owalk = f"walks ({o['steps_30s']})" if o["walks"] else f"falls at {o['fall_time']} s ({o['steps_30s']})"
            qwalk = "walks" if q.walks else f"falls at {q.fall_time:.2f} s"
            oq = "walks" if o["quick_walks"] else f"falls at {o['quick_fall_time']} s"
            lines.append(f"| {ch} | {s} | {walk} / {owalk} | {fmt(a.speed, '.2f')} / {fmt(o.get('speed'), '.2f')} "
                         f"| {fmt(a.step_duration, '.3f')} / {fmt(o.get('step_duration'), '.3f')} | {qwalk} / {oq} "
                         f"| {fmt(q.distance, '.1e')} / {fmt(o.get('distance_quick'), '.1e')} |")
    return lines


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--results", default=str(RESULTS), help="results file to write the section into ('' for none)")
    a = p.parse_args(argv)
    lines = table()
    print("\n".join(lines))
    if a.results:
        first, last = SPEED_STEPS
        body = ["## The controller against the original, on ODE", "",
                "Written by `examples/original_comparison.py`. Our numbers first; the original's (cartwheel-3d's "
                "own controller on its bundled ODE 0.9, `python/locotest/data/original.json`) second. Walks of 30 s, "
                f"dt 0.5 ms; mean speed and step duration over gait steps {first}-{last}; distance: the study's, ten "
                "steps from the fifth, divided by the height.", "",
                stamp(locotest.build_info(), machine()), ""] + lines
        print(f"results: {write_section('original-comparison', chr(10).join(body), a.results)}")


if __name__ == "__main__":
    main()
