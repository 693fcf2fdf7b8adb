add_library(uvdar_pipeline
  static_detector.cpp simd_scan.cpp simd_scan_sse2.cpp simd_scan_avx2.cpp
  code_book.cpp blink_decoder.cpp assignment.cpp tracker.cpp camera_model.cpp
  camera_pipeline.cpp adaptive_detector.cpp blink_discovery.cpp blink_discovery_avx2.cpp target_geometry.cpp pose_estimator.cpp target_filter.cpp
  neighbour_positions.cpp com_framing.cpp com_receiver.cpp com_schedule.cpp)
target_include_directories(uvdar_pipeline PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(uvdar_pipeline PUBLIC Eigen3::Eigen Threads::Threads)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  # Only these files are built for AVX2; they run only after a run-time CPU check.
  set_source_files_properties(simd_scan_avx2.cpp blink_discovery_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2")
endif()
# GCC 12's -O2 vectorises almost nothing; the discovery's plain loops beside its SSE2 ones
# (row offsets, noise sample) are written to be (Clang vectorises at -O2 already).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(blink_discovery.cpp PROPERTIES COMPILE_OPTIONS "-ftree-vectorize;-fvect-cost-model=dynamic")
endif()
