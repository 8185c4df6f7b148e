# dart: DART 6.12 from Debian (libdart-dev); only the core library (FCL and DART's own collision), never
# DART's collision-bullet component, whose single-precision Bullet would clash with the bullet adapter's
if(NOT LOCOTEST_WITH_DART)
  locotest_skip_engine("dart" "configured with LOCOTEST_WITH_DART=OFF")
  return()
endif()
locotest_add_engine(ID DART
    SOURCES dart_engine.cc
    HEADER dart_engine.h
    REGISTER "describe_dart_engine()"
    LIBRARIES dart
    DEFINITIONS LOCOTEST_DART_VERSION="${DART_VERSION}")
