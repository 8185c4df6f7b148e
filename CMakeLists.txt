cmake_minimum_required(VERSION 3.18)
project(locotest VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)  # tests/api/test_layering.py reads which include paths each layer sees
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(PkgConfig)
find_package(Threads REQUIRED)
include(cmake/LocotestDependencies.cmake)
include(cmake/LocotestEngines.cmake)
# each engine's LOCOTEST_WITH_<NAME> option and dependency (cpp/locotest/engines/<name>/find.cmake)
locotest_find_engine_dependencies(${CMAKE_CURRENT_SOURCE_DIR}/cpp/locotest/engines)

# One target per layer. Each sees only the include paths of the layers below it: no layer but an adapter is
# ever given an engine's include path, so the core, the controller, the World and the bindings cannot
# include an engine header (tests/api/test_layering.py checks the compile commands and the includes).

# --- core: the engine-neutral character model (Eigen, nlohmann_json, the standard library) ----------------
file(GLOB LOCOTEST_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/locotest/core/*.cc)
add_library(locotest_core STATIC ${LOCOTEST_CORE_SOURCES})
target_include_directories(locotest_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/cpp)
target_link_libraries(locotest_core PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json)

# --- controller: the walking controller, on the core alone -----------------------------------------------
file(GLOB LOCOTEST_CONTROLLER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/locotest/controller/*.cc)
add_library(locotest_controller STATIC ${LOCOTEST_CONTROLLER_SOURCES})
target_link_libraries(locotest_controller PUBLIC locotest_core)
# the controller alone in a loop (benchmarks/README.md): built only when asked for, not by pip
add_executable(controller_loop EXCLUDE_FROM_ALL benchmarks/controller_loop.cc)
target_link_libraries(controller_loop PRIVATE locotest_controller)

# --- engine interface: the Engine class and declared options (what an adapter or a plugin builds on) -----
add_library(locotest_engine_api STATIC cpp/locotest/engine/options.cc)
target_link_libraries(locotest_engine_api PUBLIC locotest_core)

# --- the World: registry, stepping loop and thread pool, over the engine interface ----------------------
add_library(locotest_world STATIC
    cpp/locotest/engine/registry.cc
    cpp/locotest/world.cc
    cpp/locotest/actuation.cc
    cpp/locotest/recording.cc
    cpp/locotest/step_pool.cc)
target_link_libraries(locotest_world PUBLIC locotest_controller locotest_engine_api Threads::Threads ${CMAKE_DL_LIBS})

# --- one target per adapter (cpp/locotest/engines/<name>/), then the generated registration file ---------
locotest_add_engines(${CMAKE_CURRENT_SOURCE_DIR}/cpp/locotest/engines)

# --- the Python extension ---------------------------------------------------------------------------------
find_package(Python 3.9 COMPONENTS Interpreter Development.Module REQUIRED)
find_package(pybind11 CONFIG REQUIRED)
file(GLOB LOCOTEST_BINDING_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bindings/*.cc)
pybind11_add_module(_core ${LOCOTEST_BINDING_SOURCES})
target_link_libraries(_core PRIVATE locotest_world locotest_builtin_engines)
# a digest of every C++, Python and data file of the package: experiment caches are keyed by it
file(GLOB_RECURSE _locotest_hashed CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/*.cc ${CMAKE_CURRENT_SOURCE_DIR}/cpp/*.h
     ${CMAKE_CURRENT_SOURCE_DIR}/bindings/*.cc ${CMAKE_CURRENT_SOURCE_DIR}/bindings/*.h
     ${CMAKE_CURRENT_SOURCE_DIR}/python/locotest/*.py
     ${CMAKE_CURRENT_SOURCE_DIR}/python/locotest/*/*.py ${CMAKE_CURRENT_SOURCE_DIR}/python/locotest/data/*.json
     ${CMAKE_CURRENT_SOURCE_DIR}/python/locotest/data/*/*.json)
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
set_target_properties(_core PROPERTIES INSTALL_RPATH "${LOCOTEST_ENGINE_INSTALL_RPATH}"
                                       BUILD_RPATH "${LOCOTEST_ENGINE_BUILD_RPATH}")
install(TARGETS _core LIBRARY DESTINATION locotest)
locotest_install_engine_extras()
include(cmake/LocotestTesting.cmake)


# an engine built as a plugin of its own (docs/engines.md, "A C++ plugin"); the tests load it
if(LOCOTEST_WITH_ODE)
  add_subdirectory(examples/engine_plugin)
endif()
