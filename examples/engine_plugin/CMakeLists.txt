# The example engine plugin: the ODE adapter as a shared library of its own, installed as
# locotest/plugins/liblocotest_example_plugin.so (locotest.registry.example_plugin_path()).
add_library(locotest_example_plugin MODULE ode_plugin.cc ${PROJECT_SOURCE_DIR}/cpp/locotest/engines/ode/ode_engine.cc)
target_link_libraries(locotest_example_plugin PRIVATE locotest_engine_api PkgConfig::ODE)
target_compile_definitions(locotest_example_plugin PRIVATE LOCOTEST_ODE_VERSION="${ODE_VERSION}")
# only the two entry points leave the library; its copy of the adapter and the core stays private
set_target_properties(locotest_example_plugin PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
                      PREFIX "lib" OUTPUT_NAME locotest_example_plugin)
install(TARGETS locotest_example_plugin LIBRARY DESTINATION locotest/plugins)
