# `cmake --install`: the program and its video plug-in (apps/, platform/),
# libhandcap.so with the public headers (include/handcap), the CMake package
# (find_package(handcap) -> handcap::handcap, with a version file from
# project()) and handcap.pc for pkg-config. The library links its
# dependencies privately, so the package needs no find_dependency().
include(CMakePackageConfigHelpers)

set(HANDCAP_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/handcap CACHE STRING
  "Where the CMake package files go, relative to the prefix")

install(TARGETS handcap_lib EXPORT handcapTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES ${PROJECT_SOURCE_DIR}/include/handcap/handcap.hpp ${PROJECT_BINARY_DIR}/include/handcap/version.hpp
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/handcap)
install(EXPORT handcapTargets NAMESPACE handcap:: DESTINATION ${HANDCAP_INSTALL_CMAKEDIR})

configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/handcapConfig.cmake.in
  ${PROJECT_BINARY_DIR}/cmake/handcapConfig.cmake INSTALL_DESTINATION ${HANDCAP_INSTALL_CMAKEDIR})
# 0.x: a minor version may change the API.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/cmake/handcapConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/cmake/handcapConfig.cmake ${PROJECT_BINARY_DIR}/cmake/handcapConfigVersion.cmake
  DESTINATION ${HANDCAP_INSTALL_CMAKEDIR})

# pkg-config: paths relative to ${prefix} (from pcfiledir) so the package can
# be moved after installation.
file(RELATIVE_PATH _pc_to_prefix ${CMAKE_INSTALL_FULL_LIBDIR}/pkgconfig ${CMAKE_INSTALL_PREFIX})
set(HANDCAP_PC_PREFIX "\${pcfiledir}/${_pc_to_prefix}")
configure_file(${PROJECT_SOURCE_DIR}/cmake/handcap.pc.in ${PROJECT_BINARY_DIR}/cmake/handcap.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/cmake/handcap.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)

# The README, licence and notices of the shipped data.
install(FILES ${PROJECT_SOURCE_DIR}/README.md ${PROJECT_SOURCE_DIR}/NOTICE
  ${PROJECT_SOURCE_DIR}/engine/data/PROVENANCE.md ${PROJECT_SOURCE_DIR}/engine/data/models/LICENSE-Apache-2.0
  DESTINATION ${CMAKE_INSTALL_DOCDIR})
