cmake_minimum_required(VERSION 3.25)
project(uvdar_rx VERSION 0.1.0 LANGUAGES CXX)

# The receiver daemon for UVDAR optical camera communication. Each top-level folder is one
# library target; see its README.md for what it owns and what it may depend on.

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(UVDAR_WERROR "Treat warnings as errors" ON)
option(UVDAR_BUILD_TESTS "Build the test suite" ON)
option(UVDAR_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(UVDAR_BUILD_FUZZ "Build the libFuzzer targets in fuzz/ (clang only: the fuzz preset)" OFF)

# The unit, the udev rules and the package assume /usr (and so /etc for the config):
# `cmake --install` without a prefix puts everything where the unit looks. Another prefix
# (-DCMAKE_INSTALL_PREFIX=/usr/local) works too: the unit is configured with its paths.
if(CMAKE_INSTALL_PREFIX_INITIALIZED_TO_DEFAULT)
  set(CMAKE_INSTALL_PREFIX /usr CACHE PATH "Install prefix" FORCE)
endif()
# Everything without an explicit COMPONENT is the daemon package; the client library's
# development files are component dev (protocol/CMakeLists.txt).
set(CMAKE_INSTALL_DEFAULT_COMPONENT_NAME daemon)
set(CMAKE_INSTALL_DOCDIR share/doc/uvdar-rx)
include(GNUInstallDirs)
find_package(PkgConfig REQUIRED)
find_package(Threads REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(PNG REQUIRED)  # camera masks (daemon/mask_image.cpp)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(spdlog REQUIRED)
find_package(Boost 1.74 REQUIRED)
find_package(tomlplusplus REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)

add_compile_options(-Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)
if(UVDAR_WERROR)
  add_compile_options(-Werror)
endif()

# Where the daemon looks for shipped data (codes, sample config) after installation.
set(UVDAR_DATADIR "${CMAKE_INSTALL_FULL_DATADIR}/uvdar-rx")

add_subdirectory(protocol)
add_subdirectory(pipeline)
add_subdirectory(drivers)
add_subdirectory(fakes)
add_subdirectory(daemon)
add_subdirectory(tools)
add_subdirectory(clients/wireshark)
# clients/ros/: the ROS 1 bridge node, only where ROS is installed (a status line says which).
add_subdirectory(clients/ros)

if(UVDAR_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
  add_subdirectory(clients/python)  # the Python client's tests (it needs no build)
endif()
# bench/: uvdar-bench (the range bench, always built: CI runs its regression check) and,
# with UVDAR_BUILD_BENCH, the Google Benchmark programs.
add_subdirectory(bench)
if(UVDAR_BUILD_FUZZ)
  add_subdirectory(fuzz)
endif()

# Installed files (component daemon); packaging/ owns what only the package needs.
set(UVDAR_BINDIR "${CMAKE_INSTALL_FULL_BINDIR}")
set(UVDAR_CONFDIR "${CMAKE_INSTALL_FULL_SYSCONFDIR}/uvdar-rx")
set(UVDAR_DOCDIR "${CMAKE_INSTALL_FULL_DOCDIR}")
configure_file(systemd/uvdar-rx.service.in ${PROJECT_BINARY_DIR}/systemd/uvdar-rx.service @ONLY)
configure_file(packaging/debian/conffiles.in ${PROJECT_BINARY_DIR}/packaging/conffiles @ONLY)
# systemd, udev and sysusers read /usr/lib/... (and /usr/local/lib/...): not the multiarch libdir.
install(FILES ${PROJECT_BINARY_DIR}/systemd/uvdar-rx.service DESTINATION lib/systemd/system)
install(FILES udev/60-uvdar-rx.rules DESTINATION lib/udev/rules.d)
install(FILES packaging/sysusers.d-uvdar-rx.conf DESTINATION lib/sysusers.d RENAME uvdar-rx.conf)
install(FILES packaging/sysctl.d-uvdar-rx.conf DESTINATION lib/sysctl.d RENAME 60-uvdar-rx.conf)
# FULL: GNUInstallDirs makes it /etc (not /usr/etc) for the /usr prefix.
install(FILES config/uvdar-rx.toml DESTINATION ${UVDAR_CONFDIR})
install(FILES config/sequences_L12.txt DESTINATION ${CMAKE_INSTALL_DATADIR}/uvdar-rx)
install(FILES README.md docs/deployment.md docs/clients.md DESTINATION ${CMAKE_INSTALL_DOCDIR})

include(packaging/CPack.cmake)
