add_executable(uvdar-listen uvdar_listen.cpp)
target_link_libraries(uvdar-listen PRIVATE uvdar_protocol)
install(TARGETS uvdar-listen RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
