// The one place where engines are registered by name.
#include "locotest/engine/engine.h"

#ifdef LOCOTEST_HAVE_ODE
#include "locotest/engines/ode/ode_engine.h"
#endif
#ifdef LOCOTEST_HAVE_BULLET
#include "locotest/engines/bullet/bullet_engine.h"
#endif
#ifdef LOCOTEST_HAVE_MUJOCO
#include "locotest/engines/mujoco/mujoco_engine.h"
#endif

namespace locotest {

void register_builtin_engines(EngineRegistry& r) {
#ifdef LOCOTEST_HAVE_ODE
  r.add("ode", [](const OptionMap& o) { return make_ode_engine(o, /*quick=*/false); });
  r.add("ode-quick", [](const OptionMap& o) { return make_ode_engine(o, /*quick=*/true); });
#endif
#ifdef LOCOTEST_HAVE_BULLET
  r.add("bullet", [](const OptionMap& o) { return make_bullet_engine(o); });
#endif
#ifdef LOCOTEST_HAVE_MUJOCO
  r.add("mujoco", [](const OptionMap& o) { return make_mujoco_engine(o); });
#endif
}

std::vector<std::string> engines_not_built() {
  std::vector<std::string> out;
#ifndef LOCOTEST_HAVE_ODE
  out.push_back("ode, ode-quick (configure with libode-dev)");
#endif
#ifndef LOCOTEST_HAVE_BULLET
  out.push_back("bullet (adapter not in this build)");
#endif
#ifndef LOCOTEST_HAVE_MUJOCO
  out.push_back("mujoco (adapter not in this build)");
#endif
  return out;
}

}  // namespace locotest
