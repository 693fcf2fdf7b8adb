# libFuzzer targets, one per parser of outside input (README.md). Built only with
# UVDAR_BUILD_FUZZ=ON, i.e. the `fuzz` preset: clang, every library compiled with
# -fsanitize=fuzzer-no-link,address,undefined, the targets linked with -fsanitize=fuzzer.
# tools/fuzz.sh builds and runs them.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "UVDAR_BUILD_FUZZ needs clang (libFuzzer): use the fuzz preset")
endif()

set(UVDAR_FUZZ_TARGETS "")
function(uvdar_fuzz name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ${ARGN})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer -Wno-conversion)
  set(UVDAR_FUZZ_TARGETS ${UVDAR_FUZZ_TARGETS} ${name} PARENT_SCOPE)
endfunction()

uvdar_fuzz(fuzz_datagram_daemon datagram_daemon_fuzz.cpp uvdar_daemon_core)
uvdar_fuzz(fuzz_datagram_client datagram_client_fuzz.cpp uvdar_protocol uvdar_listen_json)
uvdar_fuzz(fuzz_config config_fuzz.cpp uvdar_daemon_core)
uvdar_fuzz(fuzz_frames_csv frames_csv_fuzz.cpp uvdar_drivers)
uvdar_fuzz(fuzz_pgm pgm_fuzz.cpp uvdar_drivers)
uvdar_fuzz(fuzz_sequence sequence_fuzz.cpp uvdar_pipeline)
uvdar_fuzz(fuzz_ocamcalib ocamcalib_fuzz.cpp uvdar_pipeline)

add_custom_target(fuzz_all DEPENDS ${UVDAR_FUZZ_TARGETS})
