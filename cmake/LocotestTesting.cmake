# locotest._testing: the tests' hooks (golden-instant replay, controller probe, building blocks, controller-file
# loader), a pybind11 module of its own beside locotest._core. Included from CMakeLists.txt after _core is
# defined. Off for a plain `pip install .` (a user's package carries no test hooks); tools/bootstrap.sh, which
# sets up the test suite, and tools/sanitize.sh build it with -C cmake.define.LOCOTEST_BUILD_TESTING=ON, and
# tests/controller/test_testing_hooks.py fails when it is missing.
option(LOCOTEST_BUILD_TESTING "Build the locotest._testing extension the tests use" OFF)
if(LOCOTEST_BUILD_TESTING)
  file(GLOB LOCOTEST_TESTING_SOURCES CONFIGURE_DEPENDS
       ${CMAKE_CURRENT_SOURCE_DIR}/bindings/testing/*.cc
       ${CMAKE_CURRENT_SOURCE_DIR}/cpp/locotest/testing/*.cc)
  pybind11_add_module(_testing ${LOCOTEST_TESTING_SOURCES})
  # the hooks test the core and the controller, no engine
  target_link_libraries(_testing PRIVATE locotest_world)
  install(TARGETS _testing LIBRARY DESTINATION locotest)
endif()
