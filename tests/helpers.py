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
