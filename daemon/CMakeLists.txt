# The live view's page, embedded in the binary: nothing to install or find at run time.
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/web/live_view.html UVDAR_LIVE_VIEW_HTML)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS web/live_view.html)
configure_file(web/live_view_page.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/live_view_page.cpp @ONLY)

add_library(uvdar_daemon_core config.cpp capture_loop.cpp subscriber_table.cpp udp_server.cpp
  detector_freeze_hook.cpp pipeline_config.cpp mask_image.cpp png_writer.cpp http_server.cpp
  live_view_tap.cpp live_view.cpp ${CMAKE_CURRENT_BINARY_DIR}/live_view_page.cpp)
target_include_directories(uvdar_daemon_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(uvdar_daemon_core PUBLIC uvdar_fakes uvdar_drivers uvdar_drivers_gpio uvdar_drivers_aravis
  uvdar_drivers_v4l2 uvdar_drivers_usb uvdar_pipeline uvdar_protocol
  tomlplusplus::tomlplusplus Boost::headers PNG::PNG spdlog::spdlog)

add_executable(uvdar-rx main.cpp)
target_link_libraries(uvdar-rx PRIVATE uvdar_daemon_core PkgConfig::SYSTEMD)
install(TARGETS uvdar-rx RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
