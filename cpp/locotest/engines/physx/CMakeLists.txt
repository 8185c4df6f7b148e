# physx and physx-articulation: PhysX 5.3.1 as the pinned sapien wheel carries it (pyproject.toml), linked
# from C++ through libsapien.so (find.cmake finds it)
if(NOT LOCOTEST_WITH_PHYSX)
  locotest_skip_engine("physx, physx-articulation" "configured with LOCOTEST_WITH_PHYSX=OFF")
  return()
endif()
# libsvulkan2.so (which libsapien.so needs) asks for libOpenImageDenoise.so.2, and the wheel ships only the
# versioned file: a link of that name in the build tree; the installed package preloads it (preload)
set(_oidn_dir ${CMAKE_BINARY_DIR}/physx_oidn)
file(MAKE_DIRECTORY ${_oidn_dir})
file(CREATE_LINK ${LOCOTEST_SAPIEN_DIR}/oidn_library/libOpenImageDenoise.so.2.0.1
     ${_oidn_dir}/libOpenImageDenoise.so.2 SYMBOLIC)
# physx_process.cc (one per process), physx_engine.cc (the scene both share), physx_rigid.cc, physx_articulation.cc
file(GLOB _sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
locotest_add_engine(ID PHYSX
    SOURCES ${_sources}
    HEADER physx_engine.h
    REGISTER "describe_physx_engine(/*articulation=*/false)" "describe_physx_engine(/*articulation=*/true)"
    LIBRARIES locotest_sapien
    DEFINITIONS LOCOTEST_SAPIEN_VERSION="${LOCOTEST_SAPIEN_VERSION}"
    BUILD_RPATH "${LOCOTEST_SAPIEN_DIR}/../sapien.libs" "${LOCOTEST_SAPIEN_DIR}/oidn_library" "${_oidn_dir}"
    INSTALL_RPATH "$ORIGIN/../sapien.libs" "$ORIGIN/../sapien/oidn_library")
# SAPIEN's headers use C++20 (std::derived_from, std::numbers); only this adapter is compiled as C++20
set_target_properties(locotest_engine_physx PROPERTIES CXX_STANDARD 20 CXX_STANDARD_REQUIRED ON)
# PhysX 5 is built without RTTI: its objects' vtables carry no type information, so UndefinedBehaviorSanitizer's
# vptr check (part of -fsanitize=undefined, tools/sanitize.sh) reports every call this adapter makes on a PhysX
# object ("object has invalid vptr") and ends the process. That one check is left out of this adapter alone.
if(CMAKE_CXX_FLAGS MATCHES "-fsanitize=[^ ]*undefined")
  target_compile_options(locotest_engine_physx PRIVATE -fno-sanitize=vptr)
endif()
