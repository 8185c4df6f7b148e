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

if(LOCOTEST_WITH_PHYSX)
  # PhysX 5 as the sapien wheel carries it: its headers and libsapien.so, found from the installed package
  # without importing it (import sapien loads its renderer); the version must be pyproject.toml's pin
  find_package(Python 3.9 COMPONENTS Interpreter REQUIRED)
  file(STRINGS ${CMAKE_CURRENT_SOURCE_DIR}/pyproject.toml _sp_pin REGEX "\"sapien==[0-9.]+\"" LIMIT_COUNT 1)
  string(REGEX MATCH "sapien==[0-9][0-9.]*[0-9]" _sp_pin "${_sp_pin}")
  string(REPLACE "sapien==" "" _sp_pin "${_sp_pin}")
  execute_process(
    COMMAND ${Python_EXECUTABLE} -c "import importlib.util, importlib.metadata as m; s = importlib.util.find_spec('sapien'); print(list(s.submodule_search_locations)[0]); print(m.version('sapien'))"
    OUTPUT_VARIABLE _sp_out RESULT_VARIABLE _sp_rc ERROR_QUIET OUTPUT_STRIP_TRAILING_WHITESPACE)
  if(NOT _sp_rc EQUAL 0)
    message(FATAL_ERROR "locotest needs PhysX's headers and libsapien.so from the PyPI wheel: pip install "
                        "sapien==${_sp_pin} (pyproject.toml pins it), or configure with -DLOCOTEST_WITH_PHYSX=OFF")
  endif()
  string(REPLACE "\n" ";" _sp_lines "${_sp_out}")
  list(GET _sp_lines 0 LOCOTEST_SAPIEN_DIR)
  list(GET _sp_lines 1 LOCOTEST_SAPIEN_VERSION)
  if(NOT LOCOTEST_SAPIEN_VERSION VERSION_EQUAL _sp_pin)
    message(FATAL_ERROR "locotest is pinned to sapien==${_sp_pin} (PhysX 5.3.1) but sapien ${LOCOTEST_SAPIEN_VERSION} "
                        "is installed: pip install sapien==${_sp_pin}")
  endif()
  set(_sp_lib "${LOCOTEST_SAPIEN_DIR}/../sapien.libs/libsapien.so")
  if(NOT EXISTS "${LOCOTEST_SAPIEN_DIR}/include/physx/include/PxPhysicsAPI.h" OR NOT EXISTS "${_sp_lib}"
     OR NOT EXISTS "${LOCOTEST_SAPIEN_DIR}/oidn_library/libOpenImageDenoise.so.2.0.1")
    message(FATAL_ERROR "the installed sapien wheel (${LOCOTEST_SAPIEN_DIR}) lacks include/physx, "
                        "../sapien.libs/libsapien.so or oidn_library: pip install sapien==${_sp_pin}")
  endif()
  add_library(locotest_sapien SHARED IMPORTED)
  set_target_properties(locotest_sapien PROPERTIES
      IMPORTED_LOCATION "${_sp_lib}"
      INTERFACE_INCLUDE_DIRECTORIES "${LOCOTEST_SAPIEN_DIR}/include;${LOCOTEST_SAPIEN_DIR}/include/physx/include"
      # libsapien.so's own dependencies (libsvulkan2.so beside it, OpenImageDenoise) carry no run path:
      # DT_RPATH, unlike DT_RUNPATH, is searched for them too
      INTERFACE_LINK_OPTIONS "LINKER:--disable-new-dtags")
  message(STATUS "locotest: PhysX from sapien ${LOCOTEST_SAPIEN_VERSION} in ${LOCOTEST_SAPIEN_DIR}")
endif()
