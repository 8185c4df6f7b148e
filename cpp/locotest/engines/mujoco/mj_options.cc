#include "locotest/engines/mujoco/mj_options.h"

#include <mujoco/mujoco.h>

namespace locotest::mj {
namespace {

OptionTable<MjSettings> mujoco_option_table() {
  using S = MjSettings;
  const Bounds imp = Bounds::closed(mjMINIMP, mjMAXIMP);
  OptionTable<S> t;
  t.number("gravity", &S::gravity, -9.8, Bounds::closed(-1000, 1000), "vertical gravity (m/s^2), the original's")
      .word("integrator", &S::integrator, "euler", {"euler", "implicit", "implicitfast", "rk4"},
            "semi-implicit Euler is ODE's dWorldStep integrator; nothing has joint damping for implicitfast to treat")
      .word("solver", &S::solver, "newton", {"newton", "cg", "pgs"},
            "Newton with a tight tolerance gets close to ODE's exact LCP")
      .word("cone", &S::cone, "pyramidal", {"pyramidal", "elliptic"},
            "friction cone; ODE's approximation-1 friction is a pyramid")
      .integer("iterations", &S::iterations, 100L, Bounds::closed(1, 100000), "solver iterations")
      .integer("ls_iterations", &S::ls_iterations, 50L, Bounds::closed(1, 100000), "line-search iterations")
      .number("tolerance", &S::tolerance, 1e-10, Bounds::closed(0, 1), "solver tolerance (early termination)")
      .number("friction", &S::friction, -1, Bounds::closed(-1, 1e6), "Coulomb friction; < 0: min(body, ground), as the original")
      .number("contact_mass", &S::contact_mass, 5.0, Bounds::closed_open(1e-6, 1e6),
              "kg: turns ODE's mass-independent contact spring into MuJoCo's reference per unit effective mass")
      .number("contact_timeconst", &S::contact_timeconst, 0, Bounds::closed(0, 1e3),
              "> 0 (with contact_dampratio): one solref for every contact instead of the ODE-derived ones")
      .number("contact_dampratio", &S::contact_dampratio, 0, Bounds::closed(0, 1e3),
              "> 0 (with contact_timeconst): damping ratio of that solref")
      .number("contact_dmin", &S::contact_dmin, 0.99, imp, "contact impedance at zero penetration")
      .number("contact_dmax", &S::contact_dmax, 0.99, imp, "contact impedance at contact_width")
      .number("contact_width", &S::contact_width, 0.001, Bounds::closed(0, 1), "penetration (m) over which impedance moves")
      .number("contact_midpoint", &S::contact_midpoint, 0.5, Bounds{0, 1, true, true}, "impedance curve midpoint")
      .number("contact_power", &S::contact_power, 2.0, Bounds::closed(1, 100), "impedance curve power")
      .number("limit_timeconst", &S::limit_timeconst, 0.001, Bounds::above(0),
              "hinge and universal stops are hard in ODE (ERP 0.2, CFM 1e-10): the stiffest safe reference")
      .number("limit_dampratio", &S::limit_dampratio, 1.0, Bounds::above(0), "damping ratio of hard stops")
      .number("limit_dmin", &S::limit_dmin, 0.99, imp, "stop impedance at zero violation")
      .number("limit_dmax", &S::limit_dmax, 0.99, imp, "stop impedance at limit_width")
      .number("limit_width", &S::limit_width, 0.001, Bounds::closed(0, 1), "violation over which impedance moves")
      .word("ball_joint", &S::ball_joint, "ball", {"ball", "hinges"},
            "a MuJoCo ball joint has no gimbal lock; 'hinges' is the three-hinge Cardan chain (singular at "
            "phi1 = +-pi/2; docs/controller.md, Q2)")
      .word("cardan_branch", &S::cardan_branch, "nearest", {"nearest", "principal"},
            "Cardan triple the soft stops read: 'principal' (ODE's Euler-motor angles) or 'nearest' to the stops")
      .word("stop_axes", &S::stop_axes, "gradient", {"gradient", "motor"},
            "soft-stop torques along each Cardan angle's gradient (conservative) or the motor axes (ODE's rows)")
      .number("armature", &S::armature, 0.0, Bounds::closed(0, 1e3),
              "rotor inertia on every ball-joint and hinge dof; only the 'hinges' chain needs it");
  return t;
}

}  // namespace

const OptionTable<MjSettings>& mujoco_options() {
  static const OptionTable<MjSettings> t = mujoco_option_table();
  return t;
}

std::string mujoco_library() {
#ifdef LOCOTEST_MUJOCO_VERSION
  return std::string("MuJoCo ") + LOCOTEST_MUJOCO_VERSION;
#else
  return std::string("MuJoCo ") + mj_versionString();
#endif
}

}  // namespace locotest::mj
