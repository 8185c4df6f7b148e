// An engine built as a separate shared library and registered at run time: the ODE adapter, compiled into
// this plugin and registered as "ode-plugin". It must give the same bits as the built-in "ode" (a test says
// so). A plugin of your own follows the same pattern: build your adapter against the engine interface
// (cpp/locotest/engine/), export these two functions, and call locotest.load_engine_plugin(path).
#include "locotest/engine/registry.h"
#include "locotest/engines/ode/ode_engine.h"

extern "C" LOCOTEST_PLUGIN_EXPORT int locotest_engine_plugin_abi() { return locotest::kEnginePluginAbi; }

extern "C" LOCOTEST_PLUGIN_EXPORT void locotest_engine_plugin_register(locotest::EnginePluginHost* host) {
  locotest::EngineDescription d = locotest::describe_ode_engine(/*quick=*/false);
  d.name = "ode-plugin";
  host->add(std::move(d));
}
