# Out-of-tree clients of an installed uvdar-rx-dev (or `cmake --install <build> --component dev`):
#   cmake -S examples -B build-examples -DCMAKE_PREFIX_PATH=<prefix> && cmake --build build-examples
cmake_minimum_required(VERSION 3.25)
project(uvdar_examples LANGUAGES CXX)

find_package(uvdar 0.1 CONFIG REQUIRED)

add_executable(first_client first_client.cpp)
target_link_libraries(first_client PRIVATE uvdar::protocol)
