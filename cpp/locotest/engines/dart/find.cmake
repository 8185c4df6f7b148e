# dart: DART 6.12 from Debian (libdart-dev), found through its own CMake config
option(LOCOTEST_WITH_DART "Find DART 6.12 (Debian libdart-dev) for the dart adapter" ON)
if(LOCOTEST_WITH_DART)
  # DART's own CMake config; the core component only (FCL and DART's collision detectors), never
  # collision-bullet, whose single-precision Bullet clashes with the bullet adapter's double-precision one
  find_package(DART 6.12 CONFIG QUIET COMPONENTS dart)
  if(NOT DART_FOUND OR NOT TARGET dart)
    message(FATAL_ERROR "locotest needs DART 6.12: install the Debian package libdart-dev "
                        "(apt-get install libdart-dev), or configure with -DLOCOTEST_WITH_DART=OFF")
  endif()
  message(STATUS "locotest: DART ${DART_VERSION}")
endif()
