# ode and ode-quick: ODE from Debian (libode-dev), double precision, found through pkg-config
option(LOCOTEST_WITH_ODE "Build the ODE adapters (ode, ode-quick)" ON)
if(LOCOTEST_WITH_ODE)
  if(NOT PkgConfig_FOUND)
    message(FATAL_ERROR "locotest finds ODE through pkg-config: install the Debian package pkg-config")
  endif()
  pkg_check_modules(ODE IMPORTED_TARGET GLOBAL ode)
  if(NOT ODE_FOUND)
    message(FATAL_ERROR "locotest needs ODE (double precision): install the Debian package libode-dev, "
                        "or configure with -DLOCOTEST_WITH_ODE=OFF")
  endif()
  message(STATUS "locotest: ODE ${ODE_VERSION}")
endif()
