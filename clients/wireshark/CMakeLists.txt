# The Lua dissector needs no build. Component wireshark (not part of the packages):
#   cmake --install <build> --component wireshark
# puts it into Wireshark's global Lua plugin folder under the prefix
# (/usr/lib/<multiarch>/wireshark/plugins, where Debian's Wireshark looks). For one user,
# clients/wireshark/install.sh copies it into the personal folder instead.
install(FILES uvdar.lua DESTINATION ${CMAKE_INSTALL_LIBDIR}/wireshark/plugins COMPONENT wireshark EXCLUDE_FROM_ALL)
