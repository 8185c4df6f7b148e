# Engine adapters, one folder each: cpp/locotest/engines/<name>/ carries everything of its engine.
#   find.cmake       its LOCOTEST_WITH_<NAME> option and the find of its dependency, failing the configure step
#                    with the package to install (included here, in the top directory, so that the imported
#                    targets it makes are seen by the extension's link)
#   CMakeLists.txt   its target: locotest_add_engine(), or locotest_skip_engine() when the option is off
#   debian-packages  the Debian packages it needs, one a line (tools/bootstrap.sh installs them)
#   preload          the shared libraries Python loads before locotest._core, one a line (locotest/__init__.py)
#   tsan.supp        ThreadSanitizer suppressions for reports inside the engine's own library (tools/sanitize.sh)
# The registration file that names every built-in engine is generated from the folders at configure time
# (cmake/builtin_engines.cc.in), so adding an engine touches its folder alone (docs/engines.md).

set(LOCOTEST_ENGINE_TARGETS "" CACHE INTERNAL "")
set(LOCOTEST_ENGINE_HEADERS "" CACHE INTERNAL "")
set(LOCOTEST_ENGINE_REGISTRATIONS "" CACHE INTERNAL "")
set(LOCOTEST_ENGINE_PRELOADS "" CACHE INTERNAL "")
set(LOCOTEST_ENGINES_NOT_BUILT "" CACHE INTERNAL "")
set(LOCOTEST_ENGINE_BUILD_RPATH "" CACHE INTERNAL "")
set(LOCOTEST_ENGINE_INSTALL_RPATH "" CACHE INTERNAL "")

# locotest_add_engine(ID <ID> SOURCES <files> HEADER <header> REGISTER <descriptions>
#                     [LIBRARIES <targets>] [DEFINITIONS <defs>] [BUILD_RPATH <dirs>] [INSTALL_RPATH <dirs>])
# makes the static target locotest_engine_<id>, which alone sees the engine's include paths. HEADER (in the
# folder) declares the functions that describe its engines; each REGISTER entry is a C++ expression giving one
# EngineDescription, added to the registry in the order given.
function(locotest_add_engine)
  cmake_parse_arguments(E "" "ID;HEADER" "SOURCES;REGISTER;LIBRARIES;DEFINITIONS;BUILD_RPATH;INSTALL_RPATH" ${ARGN})
  if(NOT E_ID OR NOT E_SOURCES OR NOT E_HEADER OR NOT E_REGISTER)
    message(FATAL_ERROR "locotest_add_engine in ${CMAKE_CURRENT_SOURCE_DIR} needs ID, SOURCES, HEADER and REGISTER")
  endif()
  string(TOLOWER ${E_ID} _id)
  set(_t locotest_engine_${_id})
  add_library(${_t} STATIC ${E_SOURCES})
  target_link_libraries(${_t} PUBLIC locotest_engine_api PRIVATE ${E_LIBRARIES})
  target_compile_definitions(${_t} PRIVATE ${E_DEFINITIONS})
  file(RELATIVE_PATH _header ${PROJECT_SOURCE_DIR}/cpp ${CMAKE_CURRENT_SOURCE_DIR}/${E_HEADER})
  set(LOCOTEST_ENGINE_TARGETS ${LOCOTEST_ENGINE_TARGETS} ${_t} CACHE INTERNAL "")
  set(LOCOTEST_ENGINE_HEADERS ${LOCOTEST_ENGINE_HEADERS} ${_header} CACHE INTERNAL "")
  set(LOCOTEST_ENGINE_REGISTRATIONS ${LOCOTEST_ENGINE_REGISTRATIONS} ${E_REGISTER} CACHE INTERNAL "")
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/preload)
    set(LOCOTEST_ENGINE_PRELOADS ${LOCOTEST_ENGINE_PRELOADS} ${CMAKE_CURRENT_SOURCE_DIR}/preload CACHE INTERNAL "")
  endif()
  set(LOCOTEST_ENGINE_BUILD_RPATH ${LOCOTEST_ENGINE_BUILD_RPATH} ${E_BUILD_RPATH} CACHE INTERNAL "")
  set(LOCOTEST_ENGINE_INSTALL_RPATH ${LOCOTEST_ENGINE_INSTALL_RPATH} ${E_INSTALL_RPATH} CACHE INTERNAL "")
endfunction()

# locotest_skip_engine(<name> <why>): an engine this build leaves out, reported by locotest.engines_not_built()
function(locotest_skip_engine name why)
  set(LOCOTEST_ENGINES_NOT_BUILT "${LOCOTEST_ENGINES_NOT_BUILT}${name} (${why});" CACHE INTERNAL "")
endfunction()

function(_locotest_engine_folders dir out)
  file(GLOB _entries LIST_DIRECTORIES true ${dir}/*)
  list(SORT _entries)
  set(_folders "")
  foreach(f ${_entries})
    if(IS_DIRECTORY ${f} AND EXISTS ${f}/CMakeLists.txt)
      list(APPEND _folders ${f})
    endif()
  endforeach()
  set(${out} ${_folders} PARENT_SCOPE)
endfunction()

# every adapter's option and dependency find; a macro, so that what find.cmake sets stays in the caller's scope
macro(locotest_find_engine_dependencies dir)
  _locotest_engine_folders(${dir} _locotest_folders)
  foreach(_locotest_folder ${_locotest_folders})
    if(EXISTS ${_locotest_folder}/find.cmake)
      include(${_locotest_folder}/find.cmake)
    endif()
  endforeach()
endmacro()

# every adapter folder's target, then the generated registration file that links them all and the list of
# libraries to preload, installed beside the extension
function(locotest_add_engines dir)
  _locotest_engine_folders(${dir} _folders)
  foreach(f ${_folders})
    add_subdirectory(${f})
  endforeach()
  set(_includes "")
  foreach(h ${LOCOTEST_ENGINE_HEADERS})
    string(APPEND _includes "#include \"${h}\"\n")
  endforeach()
  set(_adds "")
  foreach(r ${LOCOTEST_ENGINE_REGISTRATIONS})
    string(APPEND _adds "  r.add(${r});\n")
  endforeach()
  set(LOCOTEST_GENERATED_INCLUDES "${_includes}")
  set(LOCOTEST_GENERATED_REGISTRATIONS "${_adds}")
  set(_generated ${CMAKE_BINARY_DIR}/generated/builtin_engines.cc)
  configure_file(${PROJECT_SOURCE_DIR}/cmake/builtin_engines.cc.in ${_generated} @ONLY)
  add_library(locotest_builtin_engines STATIC ${_generated})
  target_link_libraries(locotest_builtin_engines PUBLIC locotest_engine_api PRIVATE ${LOCOTEST_ENGINE_TARGETS})
  target_compile_definitions(locotest_builtin_engines PRIVATE
                             LOCOTEST_ENGINES_NOT_BUILT="${LOCOTEST_ENGINES_NOT_BUILT}")
  # the built engines' preload lists, one file (locotest/__init__.py reads it)
  set(_preload "# written by cmake/LocotestEngines.cmake from cpp/locotest/engines/*/preload\n")
  foreach(p ${LOCOTEST_ENGINE_PRELOADS})
    file(READ ${p} _text)
    string(APPEND _preload "${_text}")
  endforeach()
  file(WRITE ${CMAKE_BINARY_DIR}/generated/engine_preloads.txt "${_preload}")
  set_property(DIRECTORY ${PROJECT_SOURCE_DIR} APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${LOCOTEST_ENGINE_PRELOADS})
  install(FILES ${CMAKE_BINARY_DIR}/generated/engine_preloads.txt DESTINATION locotest)
endfunction()

# things an adapter installs beside the extension (e.g. the ODE RNG library); adapters append their targets
# to the LOCOTEST_ENGINE_INSTALL_TARGETS property
function(locotest_install_engine_extras)
  get_property(_hooks GLOBAL PROPERTY LOCOTEST_ENGINE_INSTALL_TARGETS)
  if(_hooks)
    install(TARGETS ${_hooks} LIBRARY DESTINATION locotest)
  endif()
endfunction()
