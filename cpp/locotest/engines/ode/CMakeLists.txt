# ode and ode-quick: ODE from Debian (libode-dev), double precision (find.cmake finds it)
if(NOT LOCOTEST_WITH_ODE)
  locotest_skip_engine("ode, ode-quick" "configured with LOCOTEST_WITH_ODE=OFF")
  return()
endif()
locotest_add_engine(ID ODE
    SOURCES ode_engine.cc
    HEADER ode_engine.h
    REGISTER "describe_ode_engine(/*quick=*/false)" "describe_ode_engine(/*quick=*/true)"
    LIBRARIES PkgConfig::ODE
    DEFINITIONS LOCOTEST_ODE_VERSION="${ODE_VERSION}")
# a per-thread random stream for ODE's quickstep, loaded ahead of the extension (see ode_rng_hook.cc and preload)
add_library(locotest_ode_rng SHARED ode_rng_hook.cc)
target_link_libraries(locotest_ode_rng PRIVATE PkgConfig::ODE ${CMAKE_DL_LIBS})
set_target_properties(locotest_ode_rng PROPERTIES CXX_VISIBILITY_PRESET hidden)
set_property(GLOBAL APPEND PROPERTY LOCOTEST_ENGINE_INSTALL_TARGETS locotest_ode_rng)
