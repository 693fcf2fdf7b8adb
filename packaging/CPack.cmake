# Debian packages (cmake --build <dir> --target package): uvdar-rx (daemon, tools, unit,
# udev rules, sysusers, config as a conffile) and uvdar-rx-dev (the protocol client library,
# its headers, CMake package config and pkg-config file). Installed with the project's prefix
# (/usr by default); dependencies come from dpkg-shlibdeps. Each package's Debian description
# (first line: the synopsis) is CPACK_DEBIAN_<COMPONENT>_DESCRIPTION.
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME uvdar-rx)
set(CPACK_PACKAGE_VENDOR "uvdar-rx developers")
set(CPACK_PACKAGE_CONTACT "uvdar-rx developers <uvdar-rx@localhost>")
set(CPACK_PACKAGING_INSTALL_PREFIX "${CMAKE_INSTALL_PREFIX}")
set(CPACK_PACKAGE_DIRECTORY "${PROJECT_BINARY_DIR}/packages")
# Stripped like Debian's packages; the build tree keeps the debug info.
set(CPACK_STRIP_FILES ON)

set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_ALL daemon dev)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)

set(CPACK_DEBIAN_DAEMON_PACKAGE_NAME uvdar-rx)
set(CPACK_DEBIAN_DAEMON_DESCRIPTION
  "UVDAR optical camera communication receiver\nTriggers UV cameras on a shared clock, decodes the blinking LED IDs of other\ndrones and streams IDs and bearings over UDP (systemd service uvdar-rx).")
# systemd-sysusers (postinst) is part of Debian 12's systemd; shlibdeps adds the libraries.
set(CPACK_DEBIAN_DAEMON_PACKAGE_DEPENDS "systemd")
set(CPACK_DEBIAN_DAEMON_PACKAGE_CONTROL_EXTRA
  "${PROJECT_BINARY_DIR}/packaging/conffiles"
  "${CMAKE_CURRENT_LIST_DIR}/debian/postinst"
  "${CMAKE_CURRENT_LIST_DIR}/debian/prerm"
  "${CMAKE_CURRENT_LIST_DIR}/debian/postrm")

set(CPACK_DEBIAN_DEV_PACKAGE_NAME uvdar-rx-dev)
set(CPACK_DEBIAN_DEV_PACKAGE_SECTION libdevel)
# The static library seals datagrams with libsodium (shlibdeps sees no shared object here).
set(CPACK_DEBIAN_DEV_PACKAGE_DEPENDS "libsodium-dev, pkgconf | pkg-config")
set(CPACK_DEBIAN_DEV_DESCRIPTION
  "uvdar-rx protocol client library (development files)\nStatic library, headers (include/uvdar/), CMake package uvdar (uvdar::protocol)\nand pkg-config module uvdar for programs that read a uvdar-rx daemon.")

include(CPack)
