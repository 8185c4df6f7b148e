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
    "precision": {
        "default": ("double", "every engine computes in double precision"),
        "physx": ("single", "PhysX 5 computes in single precision (float32); the sapien wheel has no double build"),
        "physx-articulation": ("single", "as physx"),
    },
    "mass_properties": {
        "default": (1e-9, "relative: masses and principal inertias are handed to the engine as given"),
        "physx": (1e-6, "relative: PhysX holds them as float32 (measured: 4.8e-8)"),
        "physx-articulation": (1e-6, "as physx"),
    },
    "initial_pose": {
        "default": (1e-9, "m and quaternion units: the identity pose is set, not simulated"),
        "physx": (1e-6, "float32 positions and quaternions (measured: 5.6e-8)"),
        "physx-articulation": (1e-6, "as physx"),
    },
    "start_state_pose": {
        "default": (1e-9, "against ode, which sets body states verbatim"),
        "mujoco": (1e-6, "reduced coordinates: bipv3's recorded state is a hair outside the reachable set of its "
                         "knees and ankles (its figures are rounded to 6 digits); MuJoCo keeps the reachable part"),
        "dart": (1e-6, "reduced coordinates, as mujoco: DART keeps the reachable part of bipv3's rounded state "
                       "(measured: 6e-8)"),
        "drake": (1e-6, "reduced coordinates, as mujoco and dart: the plant keeps the reachable part of bipv3's "
                        "rounded state (measured: 5.9e-8)"),
        "physx": (1e-6, "float32 positions and quaternions"),
        "physx-articulation": (6e-4, "a PhysX articulation has no universal joint: the ankle is a two-axis "
                                     "spherical joint, exp(alpha a + beta b), which cannot take bipv3's recorded "
                                     "ankle rotation Q(beta, b) Q(alpha, a) exactly: its toes sit 5.5e-4 m off (measured)"),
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
    "identity_rest": {
        "default": (1e-9, "rad and rad/s: a held-still figure without gravity keeps its zero pose for 0.5 s"),
        "physx": (1e-3, "float32: the joint anchors of bodies stored in float32 are a few 1e-8 m apart, and the "
                        "solver's correction turns the toes by 5.5e-5 rad in 0.5 s (measured)"),
        "physx-articulation": (1e-3, "as physx"),
    },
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
    "terrain_rest_height": {
        "default": (0.002, "m a box resting on a terrain box, a stair step or the lowered ground may lie off its "
                           "surface: the soft contacts sink it as on the ground plane (measured: ode 0.62 mm, bullet "
                           "1.0 mm, dart 0.11 mm, mujoco 0.006 mm)"),
    },
    "terrain_stick": {
        "default": (0.003, "m a box set on a 10 degree plane may move in 1 s: it sinks into the plane as into the "
                           "ground and does not slide (measured: ode 0.77 mm, bullet 1.13 mm, dart 0.37 mm, "
                           "mujoco 1.04 mm)"),
    },
    "weight_carried": {
        "default": (0.05, "relative: the ground force averaged over a walk against the weight (measured within 3.1 %)"),
        "dart": (0.08, "the check samples every fifth step, and DART's hard contacts chatter (the support of one "
                       "step ranges from 0 to 7 mg during a stance): sampled, 0.933 mg; averaged over every step "
                       "of the walk, 1.0045 mg (measured)"),
        "physx-articulation": (0.12, "the articulation's contacts chatter between steps: the ragdoll at rest "
                                     "carries 1.053 mg, the flat walk sampled every fifth step 1.030 mg and "
                                     "sampled at 100 Hz 1.0828 mg; averaged over every step of a walk, 1.010 mg "
                                     "on a terrain plateau (measured)"),
    },
    "reported_friction": {
        "default": (True, "a contact's force includes the friction it applied"),
        "physx": (False, "PhysX 5.3.1's contact reports (PxContactPair::extractContacts) carry the normal impulse "
                         "alone (impulse = normal x its magnitude): a contact's force is its normal force "
                         "(measured: under 1.1e-3 N tangential on a walk, ode 700 N)"),
        "physx-articulation": (False, "as physx"),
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
        "drake": (0.2, "the default discrete_contact_approximation 'lagged' bounds a step's friction by mu times "
                       "the previous step's normal force (that is what makes it convex without SAP's lift-off), so "
                       "where a foot unloads its friction ends above mu N of the new step: measured 14.9 % of the "
                       "weight per body on the walk ('sap' and 'tamsi' bound it by the step's own normal force)"),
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
        "physx": (None, "PhysX's solver batches the constraints of every island of a scene together, so a character "
                        "sharing a scene is solved in another order than alone (enhanced_determinism does not change "
                        "it): the two characters move identically to each other and 3.1 mm from the lone walk after "
                        "0.5 s (measured); that they touch only the ground is still checked"),
    },
    # -- state ---------------------------------------------------------------------------------------------
    "engine_pd_vs_explicit": {
        "default": (0.02, "of the explicit hold's peak joint angle: at dt = 0.1 ms the drive's implicit terms "
                          "differ from the explicit ones by O(w h) = 1e-3 (measured: 0.0014 physx-articulation, "
                          "0.0030 mujoco, 0.0032 ode and ode-quick, 0.0088 dart, 0.0099 physx under PGS)"),
    },
    "set_state_round_trip": {
        "default": (1e-12, "a state read back right after it was set (measured: mujoco 3e-15 through qpos)"),
        "physx": (1e-6, "PhysX stores the state as float32 (measured: 1.2e-7)"),
        "physx-articulation": (1e-6, "as physx"),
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
        "physx": ({"enhanced_determinism": "it fixes the order of islands across scene changes; a scene that is "
                                           "built once and stepped on one thread is already in one order",
                   "cpu_workers": "PhysX's worker threads split the same work without changing its arithmetic: "
                                  "the same bits with 0, 1 or 2 workers",
                   "broad_phase": "each broad phase finds the same pairs and PhysX hands them on in the same order "
                                  "(tests/conformance/test_engine_physx.py); it chooses what the step allocates"}, ""),
        "physx-articulation": ({"enhanced_determinism": "as physx", "cpu_workers": "as physx", "broad_phase": "as physx",
                                "friction_every_iteration": "the check's run steps the same bits with it off, "
                                                            "with TGS and with PGS (measured)"}, ""),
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
        "drake": ({
            "hydroelastic_modulus": {"contact_model": "hydroelastic"},
        }, "the hydroelastic modulus is a property of compliant hydroelastic geometry, which the default point "
           "contact model does not use"),
        "physx": ({
            "friction_every_iteration": {"solver": "pgs"},
            "swing_limit": {"ball_stops": "d6"},
        }, "TGS always solves friction in every iteration, so the flag acts on PGS only; the swing limit shape "
           "acts only where the ball-joint stops are PhysX's D6 limits"),
        "dart": ({
            "contact_erp": {"contact_error_allowance": 0.0},
            "contact_max_erv": {"contact_error_allowance": 0.0, "contact_erp": 1.0},
        }, "DART's hard contacts keep a foot's penetration within the 1 mm allowance, so the error reduction acts "
           "only without an allowance, and its speed cap only when it corrects all of the error in one step"),
    },
}


# Checks an engine is known to fail, each with what was measured: the test is marked as an expected failure
# (strict: once it passes, the entry must go). ``KNOWN_FAILURES[check][(engine, case)]``; case None is every case.
_SINGULAR = ("the original's ball-joint stops (core/soft_stops, the same torques as mujoco and dart) read the "
             "Cardan angles, which are undefined at the middle angle +-pi/2; instant's spine allows 1.6 rad, and in "
             "PhysX's fall the head passes the singularity at 1.65 s, where both Cardan branches read phi2 1.3 rad "
             "past its stop though the rotation lies inside the box: the stop kicks the head to 99 rad/s "
             "(mechanical energy +760 J). ODE, MuJoCo and DART falls do not pass there. PhysX's own D6 limits "
             "(ball_stops='d6') stay calm but are a pyramid on swing-twist angles, which this check reads as 2.1 rad "
             "past the Cardan box")
_UNIVERSAL = ("a PhysX articulation has no universal joint: the ankle is a two-axis spherical joint, "
              "exp(alpha a + beta b) in its frame, not the original's Q(beta, b) Q(alpha, a)")
KNOWN_FAILURES: dict[str, dict[tuple[str, object], str]] = {
    "ragdoll_energy": {
        ("drake", "instant"): "as physx: on the default 'lagged' contact the head passes the neck's Cardan "
                              "singularity at 1.68 s and the Euler-motor stop torques (core/soft_stops' twin, "
                              "locotest.soft_stops) kick it from 11 to 102 rad/s (+142 J in a step, measured); "
                              "with discrete_contact_approximation='sap' the fall does not pass there (the energy "
                              "rises 0.19 J at most)",
        ("physx", "instant"): _SINGULAR,
        ("physx-articulation", "instant"): "as physx: the head passes the spine's Cardan singularity and the "
                                           "Euler-motor stop torques kick it (+1640 J, measured)",
    },
    "ragdoll_stops": {
        ("drake", "instant"): "the kick of ragdoll_energy above: the head's neck goes 0.51 rad past its stops after it "
                              "(measured)",
        ("physx", "instant"): _SINGULAR,
        ("physx-articulation", None): _UNIVERSAL + ": bipv3's ankles go 0.12 rad past the original's stops, and "
                                      "instant's ball joints 0.59 rad after the kick (measured)",
    },
    "ragdoll_rest": {
        ("physx", None): "after the kick above the lying ragdoll still moves at 5.35 s (0.52 J)",
    },
    "hard_stop": {
        ("physx", "rElbow"): (
            "driven with 40 N m the bipv3 arm whirls about its free shoulder (ode alike: the elbow reaches -2.7, is "
            "thrown back to 0 by the whirl at 0.75 s and returns); on physx the shoulder's twist grows the other "
            "way after the elbow hits 0 at 0.6 s, and at 1 s the elbow is at its other stop, 0 rad (the stops "
            "themselves hold: lKnee and lAnkle pass, the elbow stays within -2.7 throughout)"),
        ("physx-articulation", "lAnkle"): _UNIVERSAL + ": its stop bounds the exponential coordinate, and driven "
                                          "with 40 N m the ankle rests 0.21 rad from the original's stop (measured)",
    },
    "pd_hold": {
        ("physx-articulation", "bipv3"): _UNIVERSAL + ": the knocked bipv3 comes back to within 0.063 rad of its "
                                         "pose, not 0.05 (measured)",
    },
    "pd_hold_engine_targets": {
        ("physx-articulation", None): "through the articulation's joint drives the spherical joints settle part of "
                                      "the way to a target 0.2 rad off the identity (measured: the hips and the "
                                      "spine 0.102 rad from it, the shoulders 0.197, the ankles 0.15 of 0.15; the "
                                      "hinges reach theirs), the same at dt = 0.5 ms and with the "
                                      "rotation vector of the target as an absolute drive target (0.094 rad): "
                                      "not understood yet",
    },
    "pd_hold_engine": {
        ("physx-articulation", None): _UNIVERSAL + ": through the articulation's joint drives the knocked instant's "
                                      "left ankle rests 0.0054 rad from its pose, not 0.005 (measured; the explicit "
                                      "hold's 0.0024 after 1.5 s), its foot and toes turning at 0.04 rad/s in either mode",
    },
    "set_state_round_trip": {
        ("physx-articulation", None): _UNIVERSAL + ": the check's state, an original universal rotation at each "
                                      "ankle, reads back 2.5e-3 (bipv3) and 1.0e-2 (instant) off, its part about "
                                      "a x b not being representable (measured)",
    },
}


def expect_failure(request, check: str, engine: str, case=None) -> None:
    """Marks the running test as a strict expected failure if KNOWN_FAILURES lists (engine, case)."""
    table = KNOWN_FAILURES.get(check, {})
    reason = table.get((engine, case)) or table.get((engine, None))
    if reason:
        import pytest
        request.node.add_marker(pytest.mark.xfail(reason=f"{engine}: {reason}", strict=True))


def tol(check: str, engine: str):
    """The tolerance of ``check`` for ``engine`` (its own entry, else the check's default)."""
    table = TOLERANCES[check]
    return (table[engine] if engine in table else table["default"])[0]


# Checks an engine runs in the study tier rather than in `make test` (tests/conftest.py marks them study; checks of
# the conformance and api tiers parametrised by engine), each engine with its reason: an engine slow per step
# whose share of `make test` would otherwise pass its budget.
# ``STUDY_TIER[engine] = (test function names, reason)``; the checks still run, in `make test-all`.
STUDY_TIER: dict[str, tuple[frozenset, str]] = {
    "drake": (frozenset({
        "test_ragdoll_falls_and_energy_never_grows", "test_ragdoll_joint_stops_hold_while_falling",
        "test_ragdoll_comes_to_rest_on_the_ground_and_stays", "test_ball_joint_stops_are_soft_springs",
        "test_pd_hold_brings_a_knocked_figure_back_to_its_pose", "test_an_option_changes_the_motion",
        "test_a_body_other_than_the_feet_touching_terrain_is_a_fall", "test_adding_a_character_keeps_the_others_state",
        "test_the_controller_walks_on_a_terrain_box_reading_its_forces_per_foot",
        "test_characters_apart_in_a_shared_world_walk_as_alone", "test_characters_in_worlds_of_their_own_do_not_interact",
        "test_a_character_dropped_onto_another_in_a_shared_world_lands_on_it", "test_same_inputs_same_bits",
        "test_bodies_of_one_character_pass_through_each_other",
        "test_a_character_dropped_in_a_world_of_its_own_falls_to_the_ground",
        # checks of a few seconds each that together passed make test's budget (measured: the 145 drake checks
        # of make test took 45 s of CPU, 93 s on the loaded 2-core machine; make test stands at 7.7 of its 8 min)
        "test_a_walk_touches_the_ground_with_the_feet_only", "test_hinge_and_universal_stops_are_hard",
        "test_set_state_round_trips", "test_reset_replays_from_the_start", "test_a_box_stays_put_on_a_gentle_inclined_plane",
        "test_a_box_dropped_on_a_terrain_box_rests_on_its_top", "test_the_ground_of_a_slope_down_lies_below",
        "test_fix_root_holds_the_root_when_it_is_not_body_0", "test_a_box_rests_on_the_second_step_of_a_staircase",
        "test_the_identity_pose_is_clear_of_every_stop", "test_a_number_out_of_range_is_a_value_error_naming_it",
        # the api tier's
        "test_a_hundred_characters_each_see_all_their_contacts", "test_a_character_allocates_at_most_one_megabyte",
        "test_a_character_in_a_crowd_of_one_world_allocates_at_most_one_megabyte",
        "test_reading_a_recording_never_fails_the_stepping_thread", "test_mp4_has_the_frames_size_and_duration_asked_for",
        "test_add_character_while_another_thread_steps", "test_blocks_of_steps_match_lockstep",
        "test_mjcf_kinematics_reproduce_a_recorded_pose", "test_two_threads_stepping_one_world_get_a_busy_error",
        "test_each_character_walks_as_if_alone", "test_threads_give_the_same_bits",
        "test_bvh_round_trip_puts_every_joint_within_1mm", "test_a_tiny_body_inertia_does_not_end_the_process",
    }), "drake is an engine written in Python over pydrake: about 1.2 ms of CPU a step (mujoco 0.1 ms), so the checks "
        "that walk, fall or hold for seconds of simulated time, or run the option sweep, took 8 to 180 s each on the "
        "loaded 2-core machine (the ragdoll's 7 s drop alone 184 s; in the api tier a hundred walking characters "
        "100 s, the memory counts 85 s each), and the checks of a few seconds each that together passed make test's "
        "budget; the rest (the model, options, bad input, torque sign, contacts at rest, the sliding box, fix_root) "
        "and the stored hashes (SHORT_WALKS) run in make test, about 14 s of CPU in all, these in make test-all"),
}
