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

# What the message receiver adds to the tracker thread (docs/performance.md).
add_executable(uvdar_com_bench com_bench.cpp)
target_link_libraries(uvdar_com_bench PRIVATE uvdar_fakes uvdar_pipeline benchmark::benchmark)
target_compile_options(uvdar_com_bench PRIVATE -Wno-conversion)

add_executable(uvdar_latency_probe latency_probe.cpp)
target_link_libraries(uvdar_latency_probe PRIVATE uvdar_protocol uvdar_drivers)
endif()

add_library(uvdar_bench_scoring scoring.cpp snr_scoring.cpp pose_scoring.cpp score_csv.cpp com_scoring.cpp reacquire_scoring.cpp variant_summary.cpp plot.cpp regression_guard.cpp)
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
  # settings, over the nominal renderer and three seeded variants (tuning seeds 0-3,
  # docs/bench.md), must have every recorded row (bench/expected_short.csv) and its worst
  # over the variants be no worse than recorded beyond the tolerances
  # (bench/regression_guard.hpp).
  add_test(NAME Bench.ShortScenariosNoWorseThanRecorded
    COMMAND uvdar-bench --short --variants 4 --quiet --check ${CMAKE_CURRENT_SOURCE_DIR}/expected_short.csv)
  # 1500 s: twelve scenarios since the sensitivity and re-acquisition ones came (release 127 s,
  # ASan about 5x that; it was 548 s under ASan with eight).
  set_tests_properties(Bench.ShortScenariosNoWorseThanRecorded PROPERTIES TIMEOUT 1500)
  # The recorded figures are the worst over those variants: a check run another way (here
  # the nominal renderer alone) is refused before it runs, not compared.
  add_test(NAME Bench.CheckRefusesARunMadeOtherwiseThanRecorded
    COMMAND uvdar-bench --short --quiet --check ${CMAKE_CURRENT_SOURCE_DIR}/expected_short.csv)
  set_tests_properties(Bench.CheckRefusesARunMadeOtherwiseThanRecorded PROPERTIES TIMEOUT 60
    PASS_REGULAR_EXPRESSION "was recorded by 'uvdar-bench --short --variants 4 --variants-set tuning', this run is 'uvdar-bench --short'")
endif()
