// The one place where the adapters compiled into this build are registered by name. CMake defines
// LOCOTEST_HAVE_<ENGINE> for each adapter target it builds (cpp/locotest/engines/<name>/CMakeLists.txt) and
// LOCOTEST_ENGINES_NOT_BUILT for the ones it left out.
#include "locotest/engine/registry.h"

#ifdef LOCOTEST_HAVE_ODE
#include "locotest/engines/ode/ode_engine.h"
#endif
#ifdef LOCOTEST_HAVE_BULLET
#include "locotest/engines/bullet/bullet_engine.h"
#endif
#ifdef LOCOTEST_HAVE_MUJOCO
#include "locotest/engines/mujoco/mujoco_engine.h"
#endif
#ifdef LOCOTEST_HAVE_DART
#include "locotest/engines/dart/dart_engine.h"
#endif
#ifdef LOCOTEST_HAVE_PHYSX
#include "locotest/engines/physx/physx_engine.h"
#endif

#include <sstream>

namespace locotest {

void register_builtin_engines(EngineRegistry& r) {
#ifdef LOCOTEST_HAVE_ODE
  r.add(describe_ode_engine(/*quick=*/false));
  r.add(describe_ode_engine(/*quick=*/true));
#endif
#ifdef LOCOTEST_HAVE_BULLET
  r.add(describe_bullet_engine());
#endif
#ifdef LOCOTEST_HAVE_MUJOCO
  r.add(describe_mujoco_engine());
#endif
#ifdef LOCOTEST_HAVE_DART
  r.add(describe_dart_engine());
#endif
#ifdef LOCOTEST_HAVE_PHYSX
  r.add(describe_physx_engine(/*articulation=*/false));
  r.add(describe_physx_engine(/*articulation=*/true));
#endif
  std::stringstream list(LOCOTEST_ENGINES_NOT_BUILT);  // "name (why);name (why)"
  for (std::string item; std::getline(list, item, ';');)
    if (!item.empty()) r.add_not_built(item);
}

}  // namespace locotest
