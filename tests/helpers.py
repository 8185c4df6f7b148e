"""Physics read off a World's arrays, for assertions."""
import numpy as np


def quat_to_matrix(q):
    """(n, 4) wxyz quaternions -> (n, 3, 3) rotation matrices."""
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def mechanical_energy(w, c, g=9.8):
    """Kinetic (translational + rotational) plus potential energy of a character, J."""
    m = w.body_masses(c)
    inertia = w.body_inertias(c)
    v = w.body_linear_velocities(c)
    om = w.body_angular_velocities(c)
    R = quat_to_matrix(w.body_orientations(c))
    om_body = np.einsum("nji,nj->ni", R, om)
    ke = 0.5 * np.sum(m * np.sum(v * v, axis=1)) + 0.5 * np.sum(inertia * om_body * om_body)
    pe = np.sum(m * g * w.body_positions(c)[:, 1])
    return ke + pe


def load_tool(name: str, folder: str = "tools"):
    """A script of tools/ (tools/NAME.py, or FOLDER/NAME.py) as a module, registered under locotest_NAME."""
    import importlib.util
    import sys
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / folder / f"{name}.py"
    spec = importlib.util.spec_from_file_location(f"locotest_{name}", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def mujoco_python():
    """The example engine written in Python (examples/python_engine/mujoco_python.py), loaded once."""
    import sys
    return sys.modules.get("locotest_mujoco_python") or load_tool("mujoco_python", "examples/python_engine")


def assert_walks_like(rec, ref, first=5, last=25):
    """Speed within 15 % (at least 0.05 m/s) and step duration within 5 % of the original's `ref` over steps first..last."""
    from locotest import analysis

    speed = analysis.mean_speed(rec, first, last)
    duration = analysis.mean_step_duration(rec, first, last)
    tol = max(0.15 * abs(ref["speed"]), 0.05)
    assert abs(speed - ref["speed"]) <= tol, f"speed {speed:.3f} m/s, original {ref['speed']} (tolerance {tol:.3f})"
    assert abs(duration - ref["step_duration"]) <= 0.05 * ref["step_duration"], \
        f"step duration {duration:.4f} s, original {ref['step_duration']}"


def recorded_walk(seconds: float, engine: str = "ode", hz: float = 30.0):
    """The normal walk of instant on `engine`, recorded at `hz` for `seconds` from its start."""
    import locotest
    w = locotest.World(engine)
    c = w.add_character("instant", controller="normal")
    rec = w.record(c, hz=hz)
    w.run(seconds)
    return rec
