# mujoco: MuJoCo's headers and library from the pinned PyPI wheel (pyproject.toml)
if(NOT LOCOTEST_WITH_MUJOCO)
  locotest_skip_engine("mujoco" "configured with LOCOTEST_WITH_MUJOCO=OFF")
  return()
endif()
file(GLOB _sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
# the installed extension finds the libmujoco of the mujoco package installed beside it
locotest_add_engine(ID MUJOCO
    SOURCES ${_sources}
    HEADER mujoco_engine.h
    REGISTER "describe_mujoco_engine()"
    LIBRARIES locotest_mujoco
    DEFINITIONS LOCOTEST_MUJOCO_VERSION="${LOCOTEST_MUJOCO_VERSION}"
    BUILD_RPATH "${LOCOTEST_MUJOCO_DIR}"
    INSTALL_RPATH "$ORIGIN/../mujoco")
