find_package(GTest REQUIRED)
include(GoogleTest)

function(uvdar_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE uvdar_daemon_core GTest::gtest_main GTest::gmock)
  # Test code mixes RNG integers and doubles freely; production code keeps -Wconversion.
  target_compile_options(${name} PRIVATE -Wno-conversion -Wno-sign-compare -Wno-mismatched-new-delete)
  target_compile_definitions(${name} PRIVATE
    UVDAR_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    UVDAR_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared"
    UVDAR_DAEMON_BIN="$<TARGET_FILE:uvdar-rx>"
    UVDAR_LISTEN_BIN="$<TARGET_FILE:uvdar-listen>")
  # Tests that run the real daemon (a rendering fake camera at 60 Hz) or count allocations
  # run alone: on two cores a neighbouring test makes the daemon drop frames, and a
  # dropped frame is an erasure the decoder must wait out, which is what they measure.
  if(name STREQUAL "daemon_integration_test" OR name STREQUAL "allocation_test" OR name STREQUAL "aravis_daemon_test")
    # aravis_daemon_test also binds the fake GigE camera's port: RUN_SERIAL covers it.
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120 RUN_SERIAL TRUE)
  elseif(name STREQUAL "aravis_camera_test")
    # A fake GigE camera binds 127.0.0.1:3956: one at a time.
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120 RESOURCE_LOCK gige_fake_camera)
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120)
  endif()
endfunction()

uvdar_test(protocol_test protocol_test.cpp)
uvdar_test(primitives_test spsc_ring_test.cpp latest_mailbox_test.cpp assignment_test.cpp)
uvdar_test(detector_test detector_test.cpp static_uvdar_test.cpp adaptive_detector_test.cpp)
uvdar_test(decoder_test code_book_test.cpp blink_decoder_test.cpp tracker_test.cpp)
uvdar_test(camera_model_test camera_model_test.cpp)
uvdar_test(config_test config_test.cpp)
uvdar_test(recording_test recording_test.cpp)
uvdar_test(server_test subscriber_table_test.cpp)
uvdar_test(pipeline_test camera_pipeline_test.cpp fake_backends_test.cpp)
uvdar_test(fake_scene_test scene_renderer_test.cpp)
uvdar_test(scoring_test scoring_test.cpp)
target_link_libraries(scoring_test PRIVATE uvdar_bench_scoring)
# Counts every heap allocation in the process: its own binary, so that nothing else runs.
uvdar_test(allocation_test allocation_test.cpp)
uvdar_test(daemon_integration_test daemon_integration_test.cpp)
uvdar_test(gpio_test gpio_clock_test.cpp edge_frame_pairer_test.cpp device_clock_map_test.cpp)
uvdar_test(v4l2_camera_test v4l2_camera_test.cpp)
uvdar_test(usb_devices_test usb_devices_test.cpp)
pkg_check_modules(ARAVIS_TEST REQUIRED IMPORTED_TARGET aravis-0.8)
uvdar_test(aravis_camera_test aravis_camera_test.cpp)
target_link_libraries(aravis_camera_test PRIVATE PkgConfig::ARAVIS_TEST)
add_dependencies(aravis_camera_test uvdar-rx)
uvdar_test(aravis_daemon_test aravis_daemon_test.cpp)
target_link_libraries(aravis_daemon_test PRIVATE PkgConfig::ARAVIS_TEST)
add_dependencies(aravis_daemon_test uvdar-rx)
add_dependencies(daemon_integration_test uvdar-rx uvdar-listen)

# The systemd unit, checked offline where systemd-analyze exists (skipped, not passed,
# where it does not).
find_program(SYSTEMD_ANALYZE systemd-analyze)
if(SYSTEMD_ANALYZE)
  add_test(NAME SystemdUnit.VerifiesCleanly
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/verify_unit.sh ${PROJECT_SOURCE_DIR}/systemd/uvdar-rx.service $<TARGET_FILE:uvdar-rx>)
else()
  message(STATUS "systemd-analyze not found: the unit-file test is skipped")
endif()
