# bullet: Bullet from Debian (libbullet-dev) in double precision, found through pkg-config (bullet-float64)
option(LOCOTEST_WITH_BULLET "Find Bullet (double precision) for the bullet adapter" ON)
if(LOCOTEST_WITH_BULLET)
  if(NOT PkgConfig_FOUND)
    message(FATAL_ERROR "locotest finds Bullet through pkg-config: install the Debian package pkg-config")
  endif()
  # the double-precision build carries -DBT_USE_DOUBLE_PRECISION to every user; a mismatch corrupts memory
  pkg_check_modules(BULLET IMPORTED_TARGET GLOBAL bullet-float64)
  if(NOT BULLET_FOUND)
    message(FATAL_ERROR "locotest needs Bullet in double precision (pkg-config bullet-float64): install the Debian "
                        "package libbullet-dev, or configure with -DLOCOTEST_WITH_BULLET=OFF")
  endif()
  message(STATUS "locotest: Bullet ${BULLET_VERSION} (double precision)")
endif()
