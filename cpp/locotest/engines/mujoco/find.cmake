# mujoco: MuJoCo's headers and library from the pinned PyPI wheel (pyproject.toml), found from `import mujoco`
option(LOCOTEST_WITH_MUJOCO "Find MuJoCo from the installed mujoco wheel for the mujoco adapter" ON)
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
  add_library(locotest_mujoco SHARED IMPORTED GLOBAL)
  set_target_properties(locotest_mujoco PROPERTIES
      IMPORTED_LOCATION "${LOCOTEST_MUJOCO_LIBRARY}"
      INTERFACE_INCLUDE_DIRECTORIES "${LOCOTEST_MUJOCO_DIR}/include")
  message(STATUS "locotest: MuJoCo ${LOCOTEST_MUJOCO_VERSION} from ${LOCOTEST_MUJOCO_DIR}")
endif()
