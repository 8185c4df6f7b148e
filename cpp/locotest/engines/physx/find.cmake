# physx and physx-articulation: PhysX 5 as the pinned sapien wheel carries it (its headers and libsapien.so)
option(LOCOTEST_WITH_PHYSX "Find PhysX 5 from the installed sapien wheel for the physx adapters" ON)
if(LOCOTEST_WITH_PHYSX)
  # PhysX 5 as the sapien wheel carries it: its headers and libsapien.so, found from the installed package
  # without importing it (import sapien loads its renderer); the version must be pyproject.toml's pin
  find_package(Python 3.9 COMPONENTS Interpreter REQUIRED)
  file(STRINGS ${PROJECT_SOURCE_DIR}/pyproject.toml _sp_pin REGEX "\"sapien==[0-9.]+\"" LIMIT_COUNT 1)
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
  add_library(locotest_sapien SHARED IMPORTED GLOBAL)
  set_target_properties(locotest_sapien PROPERTIES
      IMPORTED_LOCATION "${_sp_lib}"
      INTERFACE_INCLUDE_DIRECTORIES "${LOCOTEST_SAPIEN_DIR}/include;${LOCOTEST_SAPIEN_DIR}/include/physx/include"
      # libsapien.so's own dependencies (libsvulkan2.so beside it, OpenImageDenoise) carry no run path:
      # DT_RPATH, unlike DT_RUNPATH, is searched for them too
      INTERFACE_LINK_OPTIONS "LINKER:--disable-new-dtags")
  message(STATUS "locotest: PhysX from sapien ${LOCOTEST_SAPIEN_VERSION} in ${LOCOTEST_SAPIEN_DIR}")
endif()
