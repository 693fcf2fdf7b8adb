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
  # (The replay determinism test brings its own CPU load: a neighbour would only add to it.)
  if(name STREQUAL "allocation_test")
    # Also runs the in-process fake GigE camera (127.0.0.1:3956).
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120 RUN_SERIAL TRUE RESOURCE_LOCK gige_fake_camera)
  elseif(name STREQUAL "web_test")
    # Runs the daemon and, for the page, headless Chromium: longer, and alone (see above).
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE)
  elseif(name STREQUAL "daemon_auth_test" OR name STREQUAL "replay_determinism_test" OR name STREQUAL "aravis_daemon_test"
         OR name STREQUAL "wireshark_dissector_test" OR name STREQUAL "ros_bridge_test")
    # aravis_daemon_test also binds the fake GigE camera's port: RUN_SERIAL covers it.
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120 RUN_SERIAL TRUE)
  elseif(name STREQUAL "daemon_integration_test" OR name STREQUAL "com_test")
    # Thousands of rendered frames through the pipeline (com_test's end-to-end runs) or the
    # real daemon (alone, see above; DaemonMessages, DaemonPositions): under TSan on two
    # cores some took over 120 s.
    if(name STREQUAL "daemon_integration_test")
      gtest_discover_tests(${name} DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE)
    else()
      gtest_discover_tests(${name} DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 300)
    endif()
  elseif(name STREQUAL "aravis_camera_test")
    # A fake GigE camera binds 127.0.0.1:3956: one at a time.
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120 RESOURCE_LOCK gige_fake_camera)
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120)
  endif()
endfunction()

uvdar_test(protocol_test protocol_test.cpp auth_test.cpp drones_block_test.cpp messages_block_test.cpp)
uvdar_test(primitives_test spsc_ring_test.cpp latest_mailbox_test.cpp assignment_test.cpp)
uvdar_test(detector_test detector_test.cpp static_uvdar_test.cpp adaptive_detector_test.cpp blink_discovery_test.cpp
           blink_discovery_equivalence_test.cpp blink_discovery_reference.cpp)
# The reference copy of the discovery is built as the shipped one was (see pipeline/CMakeLists.txt).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(blink_discovery_reference.cpp PROPERTIES COMPILE_OPTIONS "-ftree-vectorize;-fvect-cost-model=dynamic")
endif()
uvdar_test(decoder_test code_book_test.cpp blink_decoder_test.cpp tracker_test.cpp)
uvdar_test(camera_model_test camera_model_test.cpp)
# Relative position of each neighbour from its LEDs (synthetic targets, seeded).
uvdar_test(pose_test pose_estimator_test.cpp target_filter_test.cpp neighbour_positions_test.cpp alloc_counter.cpp)
uvdar_test(config_test config_test.cpp config_nonfinite_test.cpp mask_image_test.cpp)
uvdar_test(recording_test recording_test.cpp)
uvdar_test(server_test subscriber_table_test.cpp)
uvdar_test(pipeline_test camera_pipeline_test.cpp fake_backends_test.cpp steady_grid_test.cpp)
uvdar_test(fake_scene_test scene_renderer_test.cpp scene_motion_test.cpp alloc_counter.cpp)
uvdar_test(scoring_test scoring_test.cpp reacquire_scoring_test.cpp)
# Messages over the LEDs (UVDAR-COM and ours): framing, receiver, fake transmitter end to end.
uvdar_test(com_test com_framing_test.cpp com_receiver_test.cpp alloc_counter.cpp)
target_link_libraries(scoring_test PRIVATE uvdar_bench_scoring)
uvdar_test(pose_scoring_test pose_scoring_test.cpp)
target_link_libraries(pose_scoring_test PRIVATE uvdar_bench_scoring)
uvdar_test(bench_guard_test bench_guard_test.cpp)
target_link_libraries(bench_guard_test PRIVATE uvdar_bench_scoring uvdar_bench_config)
# Counts every heap allocation per thread: its own binary, so that nothing else runs. The
# counter is linked into it, and built as a library to LD_PRELOAD under the real daemon.
add_library(uvdar_alloc_counter SHARED alloc_counter.cpp)
target_compile_definitions(uvdar_alloc_counter PRIVATE UVDAR_ALLOC_COUNTER_REPORTER)
uvdar_test(allocation_test allocation_test.cpp alloc_counter.cpp alloc_snapshot.cpp)
target_compile_definitions(allocation_test PRIVATE UVDAR_ALLOC_COUNTER_LIB="$<TARGET_FILE:uvdar_alloc_counter>")
add_dependencies(allocation_test uvdar_alloc_counter uvdar-rx)
uvdar_test(daemon_integration_test daemon_integration_test.cpp daemon_positions_test.cpp daemon_messages_test.cpp)
uvdar_test(daemon_auth_test daemon_auth_test.cpp)
uvdar_test(gpio_test gpio_clock_test.cpp edge_frame_pairer_test.cpp device_clock_map_test.cpp)
uvdar_test(v4l2_camera_test v4l2_camera_test.cpp)
uvdar_test(usb_devices_test usb_devices_test.cpp)
pkg_check_modules(ARAVIS_TEST REQUIRED IMPORTED_TARGET aravis-0.8)
target_link_libraries(allocation_test PRIVATE PkgConfig::ARAVIS_TEST)  # the in-process fake GigE camera
uvdar_test(aravis_camera_test aravis_camera_test.cpp)
target_link_libraries(aravis_camera_test PRIVATE PkgConfig::ARAVIS_TEST)
add_dependencies(aravis_camera_test uvdar-rx)
uvdar_test(aravis_daemon_test aravis_daemon_test.cpp)
target_link_libraries(aravis_daemon_test PRIVATE PkgConfig::ARAVIS_TEST)
add_dependencies(aravis_daemon_test uvdar-rx)
add_dependencies(daemon_integration_test uvdar-rx uvdar-listen)
# The live view: HTTP endpoints over raw sockets, and the page in headless Chromium.
uvdar_test(web_test web_test.cpp)
add_dependencies(web_test uvdar-rx)
# Runs the daemon three times on one recording, once beside a busy loop on every core.
uvdar_test(replay_determinism_test replay_determinism_test.cpp)
add_dependencies(replay_determinism_test uvdar-rx)

# The Wireshark dissector (clients/wireshark/) on a loopback capture of the real daemon and
# uvdar-listen; skipped where tshark is not installed.
uvdar_test(wireshark_dissector_test wireshark_dissector_test.cpp)
add_dependencies(wireshark_dissector_test uvdar-rx uvdar-listen)

# The ROS bridge against a real roscore (clients/ros/). Where ROS is not installed the test
# still exists and says why it is skipped; CI installs ROS (tools/setup-deps.sh).
find_program(UVDAR_ROSCORE_BIN roscore PATHS /usr/bin NO_DEFAULT_PATH)
find_program(UVDAR_ROSPARAM_BIN rosparam PATHS /usr/bin NO_DEFAULT_PATH)
find_program(UVDAR_ROSTOPIC_BIN rostopic PATHS /usr/bin NO_DEFAULT_PATH)
if(UVDAR_ROS_BRIDGE_BUILT AND UVDAR_ROS_PYTHONPATH AND UVDAR_ROSCORE_BIN AND UVDAR_ROSPARAM_BIN AND UVDAR_ROSTOPIC_BIN)
  uvdar_test(ros_bridge_test ros_bridge_test.cpp)
  # (RosBridge.MeasuredPosesFromADronesBlock calls the bridge's message building directly.)
  target_link_libraries(ros_bridge_test PRIVATE uvdar_ros_bridge_core)
  target_compile_definitions(ros_bridge_test PRIVATE
    UVDAR_ROS_BRIDGE_BIN="$<TARGET_FILE:uvdar_ros_bridge>"
    UVDAR_ROSCORE_BIN="${UVDAR_ROSCORE_BIN}"
    UVDAR_ROSPARAM_BIN="${UVDAR_ROSPARAM_BIN}"
    UVDAR_ROSTOPIC_BIN="${UVDAR_ROSTOPIC_BIN}"
    UVDAR_ROS_PYTHONPATH="${UVDAR_ROS_PYTHONPATH}"
    UVDAR_ROS_PYTHON="${UVDAR_ROS_PYTHON}"
    UVDAR_ROS_PROBE="${CMAKE_CURRENT_SOURCE_DIR}/ros_topic_probe.py")
  add_dependencies(ros_bridge_test uvdar-rx uvdar_ros_bridge)
endif()
# The bridge's message building, wherever the bridge builds (no roscore needed).
if(UVDAR_ROS_BRIDGE_BUILT)
  uvdar_test(ros_received_message_test ros_received_message_test.cpp)
  target_link_libraries(ros_received_message_test PRIVATE uvdar_ros_bridge_core)
endif()
if(NOT (UVDAR_ROS_BRIDGE_BUILT AND UVDAR_ROS_PYTHONPATH AND UVDAR_ROSCORE_BIN AND UVDAR_ROSPARAM_BIN AND UVDAR_ROSTOPIC_BIN))
  foreach(skipped RosBridge.PublishesTheDaemonsIds RosBridge.PublishesTheDaemonsMessages RosBridge.MeasuredPosesFromADronesBlock)
    add_test(NAME ${skipped}
      COMMAND sh -c "echo 'RosBridge skipped: ROS 1 is not installed (the bridge, its Python messages, roscore, rosparam or rostopic is missing; see the configure log). tools/setup-deps.sh installs it.'; exit 77")
    set_tests_properties(${skipped} PROPERTIES SKIP_RETURN_CODE 77)
  endforeach()
endif()

# Bad recordings, configs and datagrams through the real uvdar-rx and uvdar-listen.
uvdar_test(bad_input_test bad_input_test.cpp)
target_link_libraries(bad_input_test PRIVATE uvdar_listen_json)
add_dependencies(bad_input_test uvdar-rx uvdar-listen)

# The systemd unit (as configured for this prefix), checked offline where systemd-analyze
# exists (skipped, not passed, where it does not): verify, and an exposure of at most 2.5.
find_program(SYSTEMD_ANALYZE systemd-analyze)
if(SYSTEMD_ANALYZE)
  add_test(NAME SystemdUnit.VerifiesCleanly
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/verify_unit.sh ${PROJECT_BINARY_DIR}/systemd/uvdar-rx.service $<TARGET_FILE:uvdar-rx> 2.5)
else()
  message(STATUS "systemd-analyze not found: the unit-file test is skipped")
endif()

# The watchdog pings follow the pipeline's progress (the daemon on a fake notify socket).
uvdar_test(watchdog_test systemd/watchdog_test.cpp)
add_dependencies(watchdog_test uvdar-rx)

# The installed client library: tests/install/installed_client_test.sh installs component dev
# into a temporary prefix and builds examples/ against it (find_package and pkg-config).
# The examples get this build's CMAKE_CXX_FLAGS: a sanitizer build's library needs them.
add_test(NAME InstalledClient.BuildsAgainstInstallPrefix
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install/installed_client_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR}/examples
    ${CMAKE_COMMAND} ${CMAKE_CXX_COMPILER} "${CMAKE_CXX_FLAGS}")
set_tests_properties(InstalledClient.BuildsAgainstInstallPrefix PROPERTIES TIMEOUT 300)

# The package under real systemd: boots Debian 12 in systemd-nspawn, installs the .deb and
# checks READY, STATUS, the watchdog, no restart loop on a bad config and journald. Needs
# root, systemd-nspawn and debootstrap; skipped (exit 77) with a message otherwise. Builds
# the packages first (cpack) from this build tree.
# Only for the optimised build: a sanitizer build's package is not what a drone runs.
if(CMAKE_CXX_FLAGS MATCHES "-fsanitize")
  message(STATUS "sanitizer build: the systemd boot test of the package runs in the release build only")
else()
  add_test(NAME Systemd.PackageBootsInContainer
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/systemd/boot_test.sh ${PROJECT_BINARY_DIR})
  set_tests_properties(Systemd.PackageBootsInContainer PROPERTIES TIMEOUT 1500 SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
endif()
# uvdar-tx: the LED schedule and its loop on the fake GPIO lines, and the command line.
uvdar_test(uvdar_tx_test uvdar_tx_test.cpp)
target_link_libraries(uvdar_tx_test PRIVATE uvdar_tx_core)
target_compile_definitions(uvdar_tx_test PRIVATE UVDAR_TX_BIN="$<TARGET_FILE:uvdar-tx>")
add_dependencies(uvdar_tx_test uvdar-tx)
