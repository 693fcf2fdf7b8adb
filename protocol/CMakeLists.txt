add_library(uvdar_protocol wire.cpp auth.cpp client.cpp)
add_library(uvdar::protocol ALIAS uvdar_protocol)
# libsodium (Debian libsodium-dev): crypto_auth seals and verifies datagrams (auth.hpp).
# Debian ships no CMake package for it, so pkg-config; packaging/uvdarConfig.cmake.in makes
# the same imported target for users of the installed (static) library.
pkg_check_modules(UVDAR_SODIUM REQUIRED IMPORTED_TARGET libsodium)
target_link_libraries(uvdar_protocol PRIVATE PkgConfig::UVDAR_SODIUM)
# Installed (component dev) as a static library that clients may link into shared objects.
set_target_properties(uvdar_protocol PROPERTIES OUTPUT_NAME uvdar-protocol EXPORT_NAME protocol
  POSITION_INDEPENDENT_CODE ON)
target_compile_features(uvdar_protocol PUBLIC cxx_std_20)
# In the tree the headers are "protocol/x.hpp" under the source root; installed, they are
# <uvdar/protocol/x.hpp>, and include/uvdar keeps their own "protocol/..." includes working.
target_include_directories(uvdar_protocol PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/uvdar>)
target_compile_definitions(uvdar_protocol PUBLIC UVDAR_VERSION="${PROJECT_VERSION}")

install(TARGETS uvdar_protocol EXPORT uvdarTargets COMPONENT dev
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/uvdar/protocol
  COMPONENT dev FILES_MATCHING PATTERN "*.hpp")

include(CMakePackageConfigHelpers)
set(uvdar_cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/uvdar)
install(EXPORT uvdarTargets NAMESPACE uvdar:: DESTINATION ${uvdar_cmake_dir} COMPONENT dev)
configure_package_config_file(${PROJECT_SOURCE_DIR}/packaging/uvdarConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/uvdarConfig.cmake INSTALL_DESTINATION ${uvdar_cmake_dir})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/uvdarConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/uvdarConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/uvdarConfigVersion.cmake
  DESTINATION ${uvdar_cmake_dir} COMPONENT dev)

# pkg-config: the prefix is derived from the .pc file's own directory (relocatable).
set(uvdar_pc_dir ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
file(RELATIVE_PATH UVDAR_PC_PREFIX_FROM_PCDIR /${uvdar_pc_dir} /)
string(REGEX REPLACE "/$" "" UVDAR_PC_PREFIX_FROM_PCDIR "${UVDAR_PC_PREFIX_FROM_PCDIR}")
configure_file(${PROJECT_SOURCE_DIR}/packaging/uvdar.pc.in ${CMAKE_CURRENT_BINARY_DIR}/uvdar.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/uvdar.pc DESTINATION ${uvdar_pc_dir} COMPONENT dev)
