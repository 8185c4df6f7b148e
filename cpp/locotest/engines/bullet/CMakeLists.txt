# bullet: Bullet from Debian (libbullet-dev), the double-precision build (pkg-config bullet-float64)
if(NOT LOCOTEST_WITH_BULLET)
  locotest_skip_engine("bullet" "configured with LOCOTEST_WITH_BULLET=OFF")
  return()
endif()
locotest_add_engine(ID BULLET
    SOURCES bullet_engine.cc
    HEADER bullet_engine.h
    REGISTER "describe_bullet_engine()"
    LIBRARIES PkgConfig::BULLET
    DEFINITIONS LOCOTEST_BULLET_VERSION="${BULLET_VERSION}")
