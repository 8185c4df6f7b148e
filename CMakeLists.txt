cmake_minimum_required(VERSION 3.18)
project(locotest VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(LOCOTEST_WITH_ODE "Build the ODE adapters (ode, ode-quick)" ON)
option(LOCOTEST_WITH_BULLET "Find Bullet (double precision) for the bullet adapter" ON)
option(LOCOTEST_WITH_MUJOCO "Find MuJoCo from the installed mujoco wheel for the mujoco adapter" ON)

find_package(PkgConfig)
include(cmake/LocotestDependencies.cmake)

# --- engine-neutral core and controller: Eigen, nlohmann_json and the standard library only -------------
file(GLOB LOCOTEST_CORE_SOURCES CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/cpp/locotest/core/*.cc
     ${CMAKE_CURRENT_SOURCE_DIR}/cpp/locotest/controller/*.cc)
add_library(locotest_core STATIC ${LOCOTEST_CORE_SOURCES})
target_include_directories(locotest_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/cpp)
target_link_libraries(locotest_core PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json)

# --- engine interface, adapters and the World ------------------------------------------------------------
set(LOCOTEST_ENGINE_SOURCES
    cpp/locotest/engine/engine.cc
    cpp/locotest/engines/builtin.cc
    cpp/locotest/world.cc
    cpp/locotest/actuation.cc
    cpp/locotest/recording.cc
    cpp/locotest/step_pool.cc)
add_library(locotest_engines STATIC ${LOCOTEST_ENGINE_SOURCES})
find_package(Threads REQUIRED)
target_link_libraries(locotest_engines PUBLIC locotest_core Threads::Threads)
if(LOCOTEST_WITH_ODE)
  target_sources(locotest_engines PRIVATE cpp/locotest/engines/ode/ode_engine.cc)
  target_link_libraries(locotest_engines PRIVATE PkgConfig::ODE)
  target_compile_definitions(locotest_engines PRIVATE LOCOTEST_HAVE_ODE LOCOTEST_ODE_VERSION="${ODE_VERSION}")
endif()

if(LOCOTEST_WITH_BULLET AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/locotest/engines/bullet/bullet_engine.cc)
  target_sources(locotest_engines PRIVATE cpp/locotest/engines/bullet/bullet_engine.cc)
  target_link_libraries(locotest_engines PRIVATE PkgConfig::BULLET)
  target_compile_definitions(locotest_engines PRIVATE LOCOTEST_HAVE_BULLET LOCOTEST_BULLET_VERSION="${BULLET_VERSION}")
  set(LOCOTEST_HAVE_BULLET ON)
endif()
if(LOCOTEST_WITH_MUJOCO AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/locotest/engines/mujoco/mujoco_engine.cc)
  file(GLOB LOCOTEST_MUJOCO_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/cpp/locotest/engines/mujoco/*.cc)
  target_sources(locotest_engines PRIVATE ${LOCOTEST_MUJOCO_SOURCES})
  target_link_libraries(locotest_engines PRIVATE locotest_mujoco)
  target_compile_definitions(locotest_engines PRIVATE LOCOTEST_HAVE_MUJOCO LOCOTEST_MUJOCO_VERSION="${LOCOTEST_MUJOCO_VERSION}")
  set(LOCOTEST_HAVE_MUJOCO ON)
endif()

# --- the Python extension ---------------------------------------------------------------------------------
find_package(Python 3.9 COMPONENTS Interpreter Development.Module REQUIRED)
find_package(pybind11 CONFIG REQUIRED)
file(GLOB LOCOTEST_BINDING_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bindings/*.cc)
pybind11_add_module(_core ${LOCOTEST_BINDING_SOURCES})
target_link_libraries(_core PRIVATE locotest_engines)
# a digest of every C++ source and data file: experiment caches are keyed by it
file(GLOB_RECURSE _locotest_hashed CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/*.cc ${CMAKE_CURRENT_SOURCE_DIR}/cpp/*.h
     ${CMAKE_CURRENT_SOURCE_DIR}/bindings/*.cc ${CMAKE_CURRENT_SOURCE_DIR}/python/locotest/data/*.json)
list(SORT _locotest_hashed)
set(_locotest_digest "")
foreach(f ${_locotest_hashed})
  file(SHA1 ${f} _h)
  string(APPEND _locotest_digest ${_h})
endforeach()
string(SHA1 LOCOTEST_SOURCE_HASH "${_locotest_digest}")
target_compile_definitions(_core PRIVATE
    LOCOTEST_VERSION="${PROJECT_VERSION}"
    LOCOTEST_SOURCE_HASH="${LOCOTEST_SOURCE_HASH}"
    LOCOTEST_CXX_FLAGS="${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_RELEASE}"
    LOCOTEST_BUILD_TYPE="${CMAKE_BUILD_TYPE}")
if(LOCOTEST_WITH_ODE)
  target_compile_definitions(_core PRIVATE LOCOTEST_HAVE_ODE LOCOTEST_ODE_VERSION="${ODE_VERSION}")
endif()
if(LOCOTEST_HAVE_BULLET)
  target_compile_definitions(_core PRIVATE LOCOTEST_HAVE_BULLET LOCOTEST_BULLET_VERSION="${BULLET_VERSION}")
endif()
if(LOCOTEST_HAVE_MUJOCO)
  target_compile_definitions(_core PRIVATE LOCOTEST_HAVE_MUJOCO LOCOTEST_MUJOCO_VERSION="${LOCOTEST_MUJOCO_VERSION}")
  # the installed extension finds the libmujoco of the mujoco package installed beside it
  set_target_properties(_core PROPERTIES INSTALL_RPATH "$ORIGIN/../mujoco" BUILD_RPATH "${LOCOTEST_MUJOCO_DIR}")
endif()
install(TARGETS _core LIBRARY DESTINATION locotest)
include(cmake/LocotestTesting.cmake)
if(LOCOTEST_WITH_ODE)
  # a per-thread random stream for ODE's quickstep, loaded ahead of the extension (see ode_rng_hook.cc)
  add_library(locotest_ode_rng SHARED cpp/locotest/engines/ode/ode_rng_hook.cc)
  target_link_libraries(locotest_ode_rng PRIVATE PkgConfig::ODE ${CMAKE_DL_LIBS})
  set_target_properties(locotest_ode_rng PROPERTIES CXX_VISIBILITY_PRESET hidden)
  install(TARGETS locotest_ode_rng LIBRARY DESTINATION locotest)
endif()
