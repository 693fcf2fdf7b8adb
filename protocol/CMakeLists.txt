add_library(uvdar_protocol wire.cpp client.cpp)
target_include_directories(uvdar_protocol PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(uvdar_protocol PUBLIC UVDAR_VERSION="${PROJECT_VERSION}")
