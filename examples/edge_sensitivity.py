"""How sharp the edges of Tables 6 and 7 are: the instant normal walk on ode at time steps around bound2, and
MuJoCo's recovery from the study's second push (-150 N sideways, -250 N back, 0.2 s at the start of step 10)
with the sideways force one and two newtons either way. Near an edge the outcome is chaotic: it does not
change monotonically with the parameter, and a build whose arithmetic differs in the last bits can flip it.

    .venv/bin/python examples/edge_sensitivity.py     # about half a minute
"""
import locotest


def time_steps(engine="ode", steps_ms=(1.5, 1.55, 1.6, 1.625, 1.65, 1.6875, 1.7, 1.75)):
    cells = []
    for dt in steps_ms:
        w = locotest.World(engine, dt=dt * 1e-3)
        c = w.add_character("instant", controller="normal")
        w.run(20.0, stop_on_fall=True)
        cells.append(f"{dt} ms " + (f"falls at {w.fall_time(c):.2f} s" if w.fallen(c) else "walks"))
    print(f"{engine}, instant normal, 20 s: " + "; ".join(cells))


def pushes(engine="mujoco", sideways=(-152.0, -151.0, -150.0, -149.0, -148.0), onset_step=9):
    cells = []
    for fx in sideways:
        w = locotest.World(engine)
        c = w.add_character("instant", controller="normal")
        ctl = w.controller(c)
        while ctl.cycle < onset_step:
            w.step(1)
        w.push(c, "torso", force=(fx, 0.0, -250.0), duration=0.2)
        w.run(max(0.0, (onset_step + 10) * 0.6 - w.time) + 1.0, stop_on_fall=True)
        cells.append(f"{fx:+.0f} N " + (f"falls at {w.fall_time(c):.2f} s" if w.fallen(c) else "recovers"))
    print(f"{engine}, instant, push at the start of step {onset_step + 1}: " + "; ".join(cells))


if __name__ == "__main__":
    time_steps()
    pushes()
