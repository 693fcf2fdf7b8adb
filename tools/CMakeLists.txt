# The JSON writer is a library of its own so that tests and the fuzzers link it.
add_library(uvdar_listen_json frame_report_json.cpp)
target_link_libraries(uvdar_listen_json PUBLIC uvdar_protocol)
add_executable(uvdar-listen uvdar_listen.cpp)
target_link_libraries(uvdar-listen PRIVATE uvdar_listen_json)
install(TARGETS uvdar-listen RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# uvdar-tx drives this drone's own LEDs: it needs the GPIO seams (drivers/gpio), unlike the
# other tools, which use protocol/ only.
add_library(uvdar_tx_core uvdar_tx_loop.cpp)
target_include_directories(uvdar_tx_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(uvdar_tx_core PUBLIC uvdar_drivers uvdar_pipeline)
add_executable(uvdar-tx uvdar_tx.cpp)
target_link_libraries(uvdar-tx PRIVATE uvdar_tx_core uvdar_drivers_gpio)
install(TARGETS uvdar-tx RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
