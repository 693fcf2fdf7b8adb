# The JSON writer is a library of its own so that tests and the fuzzers link it.
add_library(uvdar_listen_json frame_report_json.cpp)
target_link_libraries(uvdar_listen_json PUBLIC uvdar_protocol)
add_executable(uvdar-listen uvdar_listen.cpp)
target_link_libraries(uvdar-listen PRIVATE uvdar_listen_json)
install(TARGETS uvdar-listen RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
