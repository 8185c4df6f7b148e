# Engine adapters, one folder each: cpp/locotest/engines/<name>/CMakeLists.txt calls locotest_add_engine().
# Adding an engine touches only its folder, one registration line in cpp/locotest/engines/builtin.cc and the
# find of its dependency (docs/engines.md, "Adding an engine").

set(LOCOTEST_ENGINE_TARGETS "" CACHE INTERNAL "")
set(LOCOTEST_ENGINE_DEFINES "" CACHE INTERNAL "")
set(LOCOTEST_ENGINES_NOT_BUILT "" CACHE INTERNAL "")
set(LOCOTEST_ENGINE_BUILD_RPATH "" CACHE INTERNAL "")
set(LOCOTEST_ENGINE_INSTALL_RPATH "" CACHE INTERNAL "")

# locotest_add_engine(ID <ID> SOURCES <files> [LIBRARIES <targets>] [DEFINITIONS <defs>]
#                     [BUILD_RPATH <dirs>] [INSTALL_RPATH <dirs>])
# makes the static target locotest_engine_<id>, which alone sees the engine's include paths, and defines
# LOCOTEST_HAVE_<ID> for builtin.cc.
function(locotest_add_engine)
  cmake_parse_arguments(E "" "ID" "SOURCES;LIBRARIES;DEFINITIONS;BUILD_RPATH;INSTALL_RPATH" ${ARGN})
  string(TOLOWER ${E_ID} _id)
  set(_t locotest_engine_${_id})
  add_library(${_t} STATIC ${E_SOURCES})
  target_link_libraries(${_t} PUBLIC locotest_engine_api PRIVATE ${E_LIBRARIES})
  target_compile_definitions(${_t} PRIVATE ${E_DEFINITIONS})
  set(LOCOTEST_ENGINE_TARGETS ${LOCOTEST_ENGINE_TARGETS} ${_t} CACHE INTERNAL "")
  set(LOCOTEST_ENGINE_DEFINES ${LOCOTEST_ENGINE_DEFINES} LOCOTEST_HAVE_${E_ID} CACHE INTERNAL "")
  set(LOCOTEST_ENGINE_BUILD_RPATH ${LOCOTEST_ENGINE_BUILD_RPATH} ${E_BUILD_RPATH} CACHE INTERNAL "")
  set(LOCOTEST_ENGINE_INSTALL_RPATH ${LOCOTEST_ENGINE_INSTALL_RPATH} ${E_INSTALL_RPATH} CACHE INTERNAL "")
endfunction()

# locotest_skip_engine(<name> <why>): an engine this build leaves out, reported by locotest.engines_not_built()
function(locotest_skip_engine name why)
  set(LOCOTEST_ENGINES_NOT_BUILT "${LOCOTEST_ENGINES_NOT_BUILT}${name} (${why});" CACHE INTERNAL "")
endfunction()

# every adapter folder with a CMakeLists.txt, then the registration file that links them all
function(locotest_add_engines dir)
  file(GLOB _folders LIST_DIRECTORIES true ${dir}/*)
  list(SORT _folders)
  foreach(f ${_folders})
    if(IS_DIRECTORY ${f} AND EXISTS ${f}/CMakeLists.txt)
      add_subdirectory(${f})
    endif()
  endforeach()
  add_library(locotest_builtin_engines STATIC ${dir}/builtin.cc)
  target_link_libraries(locotest_builtin_engines PUBLIC locotest_engine_api PRIVATE ${LOCOTEST_ENGINE_TARGETS})
  target_compile_definitions(locotest_builtin_engines PRIVATE ${LOCOTEST_ENGINE_DEFINES}
                             LOCOTEST_ENGINES_NOT_BUILT="${LOCOTEST_ENGINES_NOT_BUILT}")
endfunction()

# things an adapter installs beside the extension (e.g. the ODE RNG library); adapters append install code
# through the LOCOTEST_ENGINE_INSTALL_HOOKS property
function(locotest_install_engine_extras)
  get_property(_hooks GLOBAL PROPERTY LOCOTEST_ENGINE_INSTALL_TARGETS)
  if(_hooks)
    install(TARGETS ${_hooks} LIBRARY DESTINATION locotest)
  endif()
endfunction()
