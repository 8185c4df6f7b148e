# locotest._testing: the tests' hooks (golden-instant replay, controller probe, building blocks, controller-file
# loader), a pybind11 module of its own beside the shipped locotest._core. Included from CMakeLists.txt after
# _core is defined; -DLOCOTEST_BUILD_TESTING=OFF leaves it out (the tests that need it then skip).
option(LOCOTEST_BUILD_TESTING "Build the locotest._testing extension the tests use" ON)
if(LOCOTEST_BUILD_TESTING)
  file(GLOB LOCOTEST_TESTING_SOURCES CONFIGURE_DEPENDS
       ${CMAKE_CURRENT_SOURCE_DIR}/bindings/testing/*.cc
       ${CMAKE_CURRENT_SOURCE_DIR}/cpp/locotest/testing/*.cc)
  pybind11_add_module(_testing ${LOCOTEST_TESTING_SOURCES})
  target_link_libraries(_testing PRIVATE locotest_engines)
  if(LOCOTEST_HAVE_MUJOCO)
    # like _core: the libmujoco of the mujoco package installed beside it
    set_target_properties(_testing PROPERTIES INSTALL_RPATH "$ORIGIN/../mujoco" BUILD_RPATH "${LOCOTEST_MUJOCO_DIR}")
  endif()
  install(TARGETS _testing LIBRARY DESTINATION locotest)
endif()
