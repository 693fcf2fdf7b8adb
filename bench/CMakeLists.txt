if(UVDAR_BUILD_BENCH)
find_package(benchmark REQUIRED)
add_executable(uvdar_detector_bench detector_bench.cpp)
target_link_libraries(uvdar_detector_bench PRIVATE uvdar_pipeline opencv_imgproc opencv_core benchmark::benchmark)
target_compile_options(uvdar_detector_bench PRIVATE -Wno-conversion)

# The frame shift's copy and the locks left on the per-frame path (docs/performance.md).
pkg_check_modules(GLIB_BENCH REQUIRED IMPORTED_TARGET glib-2.0)
add_executable(uvdar_shift_bench shift_bench.cpp)
target_link_libraries(uvdar_shift_bench PRIVATE PkgConfig::GLIB_BENCH Boost::headers benchmark::benchmark Threads::Threads)
target_compile_options(uvdar_shift_bench PRIVATE -Wno-conversion)

# What sealing and verifying a datagram costs (protocol 1.2 authentication).
add_executable(uvdar_protocol_bench protocol_bench.cpp)
target_link_libraries(uvdar_protocol_bench PRIVATE uvdar_protocol benchmark::benchmark)
target_compile_options(uvdar_protocol_bench PRIVATE -Wno-conversion)

add_executable(uvdar_latency_probe latency_probe.cpp)
target_link_libraries(uvdar_latency_probe PRIVATE uvdar_protocol uvdar_drivers)
endif()

add_library(uvdar_bench_scoring scoring.cpp plot.cpp regression_guard.cpp)
target_include_directories(uvdar_bench_scoring PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(uvdar_bench_scoring PUBLIC uvdar_fakes uvdar_pipeline opencv_imgproc opencv_imgcodecs opencv_core)
# The daemon's settings, read by the daemon's own config loader (bench/ may depend on all).
add_library(uvdar_bench_config shipped_config.cpp)
target_include_directories(uvdar_bench_config PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(uvdar_bench_config PUBLIC uvdar_daemon_core uvdar_pipeline)
add_executable(uvdar-bench uvdar_bench.cpp)
target_link_libraries(uvdar-bench PRIVATE uvdar_bench_scoring uvdar_bench_config uvdar_drivers)
target_compile_definitions(uvdar-bench PRIVATE UVDAR_SCENARIO_DIR="${CMAKE_CURRENT_SOURCE_DIR}/scenarios"
  UVDAR_SHIPPED_CONFIG="${PROJECT_SOURCE_DIR}/config/uvdar-rx.toml")
install(TARGETS uvdar-bench RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

if(UVDAR_BUILD_TESTS)
  # The regression guard: the short version of every scenario, every mode on the shipped
  # settings, must have every recorded row (bench/expected_short.csv) and be no worse than
  # it beyond the tolerances (bench/regression_guard.hpp).
  add_test(NAME Bench.ShortScenariosNoWorseThanRecorded
    COMMAND uvdar-bench --short --quiet --check ${CMAKE_CURRENT_SOURCE_DIR}/expected_short.csv)
  set_tests_properties(Bench.ShortScenariosNoWorseThanRecorded PROPERTIES TIMEOUT 900)
endif()
