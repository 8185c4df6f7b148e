#include "locotest/engines/mujoco/mj_softness.h"

#include <algorithm>
#include <cmath>

namespace locotest::mj {

void ode_contact_reference(double erp, double cfm, double dt, double contact_mass, double* timeconst,
                           double* dampratio) {
  // ODE spring per contact: k = ERP/(dt CFM) N/m, c = (1 - ERP)/CFM N s/m; per unit effective mass
  // these are k/m and c/m, i.e. natural frequency w = sqrt(k/m) and damping ratio c/(2 sqrt(k m));
  // MuJoCo's (timeconst, dampratio) reference gives w = 1/(timeconst dampratio), damping 2/timeconst
  const double k = erp / (dt * cfm) / contact_mass;
  const double b = (1 - erp) / cfm / contact_mass;
  double tc = 2.0 / b;
  double zeta = b / (2.0 * std::sqrt(k));
  // MuJoCo's reference is unstable below two steps: stiffest stable, at most critically damped
  if (tc < 2 * dt) {
    tc = 2 * dt;
    zeta = std::min(zeta, 1.0);
  }
  *timeconst = tc;
  *dampratio = zeta;
}

void apply_softness(mjModel* m, const std::vector<MjCharacter>& chars, const std::vector<int>& geom_char,
                    const std::vector<int>& geom_body, const MjSettings& s) {
  const double dt = m->opt.timestep;
  for (int g = 0; g < m->ngeom; ++g) {
    if (geom_char[g] < 0) continue;
    const Body& bd = chars[geom_char[g]].model.bodies[geom_body[g]];
    double tc, zeta;
    if (s.contact_timeconst > 0) {
      tc = s.contact_timeconst;
      zeta = s.contact_dampratio;
    } else {
      ode_contact_reference(bd.soft_erp, bd.soft_cfm, dt, s.contact_mass, &tc, &zeta);
    }
    m->geom_solref[mjNREF * g] = tc;
    m->geom_solref[mjNREF * g + 1] = zeta;
    mjtNum* imp = m->geom_solimp + mjNIMP * g;
    imp[0] = s.contact_dmin;
    imp[1] = s.contact_dmax;
    imp[2] = s.contact_width;
    imp[3] = s.contact_midpoint;
    imp[4] = s.contact_power;
  }
}

}  // namespace locotest::mj
