"""The conformance suite's per-engine tolerances, in one table, each with its reason.

``TOLERANCES[check][engine]`` is ``(value, reason)``; an engine the check does not list gets
``TOLERANCES[check]["default"]``, so a newly registered engine is held to the default of every check.
Loosen a figure for one engine only, with the reason it cannot do better. ``None`` means the check does not
apply to that engine (the reason says why). Figures called "measured" are what the check itself reports on
this build (run it with ``-rA`` or read its assertion message).
"""
from __future__ import annotations

TOLERANCES: dict[str, dict[str, tuple[object, str]]] = {
    # -- the model -----------------------------------------------------------------------------------------
    "mass_properties": {
        "default": (1e-9, "relative: masses and principal inertias are handed to the engine as given"),
    },
    "initial_pose": {
        "default": (1e-9, "m and quaternion units: the identity pose is set, not simulated"),
    },
    "start_state_pose": {
        "default": (1e-9, "against ode, which sets body states verbatim"),
        "mujoco": (1e-6, "reduced coordinates: bipv3's recorded state is a hair outside the reachable set of its "
                         "knees and ankles (its figures are rounded to 6 digits); MuJoCo keeps the reachable part"),
        "dart": (1e-6, "reduced coordinates, as mujoco: DART keeps the reachable part of bipv3's rounded state "
                       "(measured: 6e-8)"),
    },
    # -- the ragdoll --------------------------------------------------------------------------------------
    "ragdoll_rest_ke": {
        "default": (0.5, "J: instant dropped unactuated is at rest when its kinetic energy stays below this, what a "
                         "limb swinging freely on an undamped shoulder keeps (at rest by 4.2 s on ode, ode-quick, "
                         "bullet and mujoco 3.3.7)"),
        "mujoco": (1.6, "J: on MuJoCo 4.1.0 the fall ends with the left upper arm swinging on its shoulder (a ball "
                        "joint without stops or damping) at 1.51 to 1.53 J for as long as it is simulated (measured to "
                        "16 s), a pendulum its contacts no longer damp; below 1.6 J from 4.8 s, the root then drifts 6 mm"),
    },
    "ragdoll_settle_by": {
        "default": (5.0, "s: the dropped instant is at rest by then (measured: 4.2 s at most)"),
        "dart": (6.0, "s: DART's contacts are hard, with no contact damping, and bounce down to its 0.1 m/s "
                      "threshold, so the lying ragdoll rocks longer (measured: at rest from 5.5 s; 4.0 s with "
                      "lcp_solver='pgs')"),
    },
    # -- joints --------------------------------------------------------------------------------------------
    "torque_sign": {
        "default": (0.01, "relative error of the angular momentum a joint torque gives each side of the joint, "
                          "about the joint's anchor, after 5 ms from rest (measured: below 1e-3 everywhere)"),
    },
    "hard_stop": {
        "default": (1e-3, "rad past a hinge or universal stop under a constant 40 N m, once settled "
                          "(ERP 0.2, CFM 1e-10: measured below 1e-4)"),
    },
    "hard_stop_transient": {
        "default": (0.05, "rad past the stop at any time while it is reached (measured: 2e-3 at most)"),
    },
    "soft_stop": {
        "default": (0.3, "relative error of the overshoot of a ball-joint stop under a constant torque against "
                         "the spring k = ERP / (dt CFM) of the character file (median over 1 s; measured "
                         "within 10 %)"),
    },
    # -- contacts ------------------------------------------------------------------------------------------
    "contact_height": {
        "default": (0.005, "m a contact point may lie off the ground plane: the soft contacts of the original "
                           "sink a foot by a few mm (measured: ode 1.9, bullet 2.0, mujoco 0.6)"),
    },
    "weight_carried": {
        "default": (0.05, "relative: the ground force averaged over a walk against the weight (measured within 3.1 %)"),
        "dart": (0.08, "the check samples every fifth step, and DART's hard contacts chatter (the support of one "
                       "step ranges from 0 to 7 mg during a stance): sampled, 0.933 mg; averaged over every step "
                       "of the walk, 1.0045 mg (measured)"),
    },
    "friction_bound": {
        "default": (1e-3, "of the weight: the tangential force on a body, per friction direction, beyond mu "
                          "times its normal force (ode-quick measured 2e-4: 20 PGS sweeps)"),
        "ode": (0.02, "Dantzig's LCP bounds each friction row by the normal force found so far when the row "
                      "enters, so a point can end above mu N while its neighbours take less (measured: 0.8 % of "
                      "the weight per body, 12 % per point)"),
        "bullet": (0.06, "a point whose normal impulse fell back to zero during the PGS sweeps keeps its "
                         "friction impulse (Bullet skips its friction rows then; measured: 4.2 % at most)"),
        "dart": (0.2, "DART's copy of ODE's Dantzig solver, as ode, but FCL's box-box test gives fewer points (2.3 "
                      "a step over a walk, ode 3.3), so the normal force a friction row was bounded by moves "
                      "further: measured 17 % of the weight per body (0 with lcp_solver='pgs')"),
    },
    "sliding_deceleration": {
        "default": (0.02, "relative: a box pushed across the ground accelerates at F / m - mu g "
                          "(measured: ode, ode-quick, bullet to 1e-4)"),
        "mujoco": (0.05, "the soft pyramidal cone ties each friction impulse to a normal one: the pushed box "
                         "rocks, loses contact for some steps and gains speed 2.7 % slower (measured)"),
    },
    "shared_world_motion": {
        "default": (1e-9, "m: two characters 3 m apart in one engine world move as each does alone (they never meet)"),
        "ode-quick": (None, "quickstep shuffles its constraint rows with one random stream per engine world, so "
                            "a character sharing a world gets other draws than alone and its walk drifts apart; "
                            "that it touches only the ground is still checked"),
    },
    # -- state ---------------------------------------------------------------------------------------------
    "set_state_round_trip": {
        "default": (1e-12, "a state read back right after it was set (measured: mujoco 3e-15 through qpos)"),
    },
    "add_character_keeps_state": {
        "default": (1e-12, "the bodies of a character already in a shared world, before and after another is "
                           "added (an engine that rebuilds its model puts them back from their states)"),
    },
    "fix_root_drift": {
        "default": (1e-5, "m the held root may move in 0.5 s under gravity: a fixed joint is a constraint "
                          "whose error the solver corrects each step (measured: ode 1e-10, bullet 6e-8, "
                          "ode-quick 2.4e-7 after its 20 sweeps; mujoco welds the root, 0)"),
    },
    # -- options -------------------------------------------------------------------------------------------
    # options whose change leaves the short run of the option check bit for bit the same, by design
    "option_without_effect": {
        "default": ({}, "every option changes the motion"),
        "ode": ({"broadphase": "the ground is the only static geometry, so either broad phase finds the same pairs "
                               "in the same order (docs/engines.md)"}, ""),
        "ode-quick": ({"broadphase": "as for ode"}, ""),
        "bullet": ({"split_impulse": "Bullet splits the impulse only of contacts deeper than its "
                                     "m_splitImpulsePenetrationThreshold, 4 cm; a character's stay shallower "
                                     "(a box set 3 cm into the ground steps the same bits either way, 5 cm not)"},
                   ""),
        "dart": ({"secondary_pgs": "DART's PGS fallback runs only on a step where Dantzig's pivoting fails, and "
                                   "none of the check's steps does"}, ""),
    },
    # options that act only in a setting other than the defaults: the check compares both runs in it
    "option_setting": {
        "default": ({}, "no option needs another to act"),
        "mujoco": ({
            "contact_width": {"contact_dmin": 0.9},
            "contact_midpoint": {"contact_dmin": 0.9},
            "contact_power": {"contact_dmin": 0.9},
            "limit_width": {"limit_dmin": 0.9},
            "contact_timeconst": {"contact_timeconst": 0.02, "contact_dampratio": 1.0},
            "contact_dampratio": {"contact_timeconst": 0.02, "contact_dampratio": 1.0},
            "ball_joint": {"armature": 0.001},
        }, "the solimp curve's width, midpoint and power shape the impedance between dmin and dmax, which are "
           "equal by default; timeconst and dampratio are set together or not at all; a ball joint as three "
           "hinges steps the driven light bodies of the check stably only with armature (docs/engines.md pairs "
           "them)"),
        "dart": ({
            "contact_erp": {"contact_error_allowance": 0.0},
            "contact_max_erv": {"contact_error_allowance": 0.0, "contact_erp": 1.0},
        }, "DART's hard contacts keep a foot's penetration within the 1 mm allowance, so the error reduction acts "
           "only without an allowance, and its speed cap only when it corrects all of the error in one step"),
    },
}


def tol(check: str, engine: str):
    """The tolerance of ``check`` for ``engine`` (its own entry, else the check's default)."""
    table = TOLERANCES[check]
    return (table[engine] if engine in table else table["default"])[0]
