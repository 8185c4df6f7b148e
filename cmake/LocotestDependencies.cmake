# Finds the dependencies of locotest's engine-neutral layers; a missing one stops the configure step naming the
# package to install. Each engine finds its own in cpp/locotest/engines/<name>/find.cmake.

find_package(Eigen3 3.3 NO_MODULE)
if(NOT TARGET Eigen3::Eigen)
  message(FATAL_ERROR "locotest needs Eigen 3: install the Debian package libeigen3-dev (apt-get install libeigen3-dev)")
endif()

find_package(nlohmann_json 3.2 QUIET)
if(NOT TARGET nlohmann_json::nlohmann_json)
  message(FATAL_ERROR "locotest needs nlohmann/json: install the Debian package nlohmann-json3-dev")
endif()

