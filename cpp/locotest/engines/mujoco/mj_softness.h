// ODE's contact softness (ERP, CFM per body) as MuJoCo's contact reference (solref) and impedance (solimp).
#pragma once

#include <mujoco/mujoco.h>

#include <vector>

#include "locotest/engines/mujoco/mj_character.h"
#include "locotest/engines/mujoco/mj_options.h"

namespace locotest::mj {

/// MuJoCo's (timeconst, dampratio) reference for ODE's contact spring of the given ERP and CFM at step dt,
/// per unit effective mass contact_mass (kg); at least two steps, then at most critically damped.
void ode_contact_reference(double erp, double cfm, double dt, double contact_mass, double* timeconst,
                           double* dampratio);

/// Writes geom_solref and geom_solimp of every character geom (geom_char[g] >= 0) for m->opt.timestep:
/// contact_timeconst/contact_dampratio when set, otherwise the body's ODE softness.
void apply_softness(mjModel* m, const std::vector<MjCharacter>& chars, const std::vector<int>& geom_char,
                    const std::vector<int>& geom_body, const MjSettings& s);

}  // namespace locotest::mj
