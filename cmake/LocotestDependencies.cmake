# Finds locotest's dependencies; a missing one stops the configure step naming the package to install.

find_package(Eigen3 3.3 NO_MODULE)
if(NOT TARGET Eigen3::Eigen)
  message(FATAL_ERROR "locotest needs Eigen 3: install the Debian package libeigen3-dev (apt-get install libeigen3-dev)")
endif()

find_package(nlohmann_json 3.2 QUIET)
if(NOT TARGET nlohmann_json::nlohmann_json)
  message(FATAL_ERROR "locotest needs nlohmann/json: install the Debian package nlohmann-json3-dev")
endif()

if(NOT PkgConfig_FOUND AND (LOCOTEST_WITH_ODE OR LOCOTEST_WITH_BULLET))
  message(FATAL_ERROR "locotest finds ODE and Bullet through pkg-config: install the Debian package pkg-config")
endif()

if(LOCOTEST_WITH_ODE)
  pkg_check_modules(ODE IMPORTED_TARGET ode)
  if(NOT ODE_FOUND)
    message(FATAL_ERROR "locotest needs ODE (double precision): install the Debian package libode-dev, "
                        "or configure with -DLOCOTEST_WITH_ODE=OFF")
  endif()
  message(STATUS "locotest: ODE ${ODE_VERSION}")
endif()

if(LOCOTEST_WITH_BULLET)
  # the double-precision build carries -DBT_USE_DOUBLE_PRECISION to every user; a mismatch corrupts memory
  pkg_check_modules(BULLET IMPORTED_TARGET bullet-float64)
  if(NOT BULLET_FOUND)
    message(FATAL_ERROR "locotest needs Bullet in double precision (pkg-config bullet-float64): install the Debian "
                        "package libbullet-dev, or configure with -DLOCOTEST_WITH_BULLET=OFF")
  endif()
  message(STATUS "locotest: Bullet ${BULLET_VERSION} (double precision)")
endif()

if(LOCOTEST_WITH_MUJOCO)
  # the same libmujoco that `import mujoco` loads, so C++ and Python agree on one MuJoCo
  find_package(Python 3.9 COMPONENTS Interpreter REQUIRED)
  execute_process(
    COMMAND ${Python_EXECUTABLE} -c "import mujoco, os; print(os.path.dirname(mujoco.__file__)); print(mujoco.__version__)"
    OUTPUT_VARIABLE _mj_out RESULT_VARIABLE _mj_rc ERROR_QUIET OUTPUT_STRIP_TRAILING_WHITESPACE)
  if(NOT _mj_rc EQUAL 0)
    message(FATAL_ERROR "locotest needs MuJoCo's headers and library from the PyPI wheel: pip install mujoco "
                        "(pyproject.toml pins the version), or configure with -DLOCOTEST_WITH_MUJOCO=OFF")
  endif()
  string(REPLACE "\n" ";" _mj_lines "${_mj_out}")
  list(GET _mj_lines 0 LOCOTEST_MUJOCO_DIR)
  list(GET _mj_lines 1 LOCOTEST_MUJOCO_VERSION)
  file(GLOB _mj_lib "${LOCOTEST_MUJOCO_DIR}/libmujoco.so*")
  if(NOT EXISTS "${LOCOTEST_MUJOCO_DIR}/include/mujoco/mujoco.h" OR NOT _mj_lib)
    message(FATAL_ERROR "the installed mujoco wheel (${LOCOTEST_MUJOCO_DIR}) has no include/mujoco/mujoco.h or "
                        "libmujoco.so: pip install the version pyproject.toml pins")
  endif()
  list(GET _mj_lib 0 LOCOTEST_MUJOCO_LIBRARY)
  add_library(locotest_mujoco SHARED IMPORTED)
  set_target_properties(locotest_mujoco PROPERTIES
      IMPORTED_LOCATION "${LOCOTEST_MUJOCO_LIBRARY}"
      INTERFACE_INCLUDE_DIRECTORIES "${LOCOTEST_MUJOCO_DIR}/include")
  message(STATUS "locotest: MuJoCo ${LOCOTEST_MUJOCO_VERSION} from ${LOCOTEST_MUJOCO_DIR}")
endif()

if(LOCOTEST_WITH_DART)
  # DART's own CMake config; the core component only (FCL and DART's collision detectors), never
  # collision-bullet, whose single-precision Bullet clashes with the bullet adapter's double-precision one
  find_package(DART 6.12 CONFIG QUIET COMPONENTS dart)
  if(NOT DART_FOUND OR NOT TARGET dart)
    message(FATAL_ERROR "locotest needs DART 6.12: install the Debian package libdart-dev "
                        "(apt-get install libdart-dev), or configure with -DLOCOTEST_WITH_DART=OFF")
  endif()
  message(STATUS "locotest: DART ${DART_VERSION}")
endif()
