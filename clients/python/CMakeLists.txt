# The Python client's tests (the package itself needs no build: clients/python/README.md).
# Debian's interpreter, which tools/setup-deps.sh provisions (venv, setuptools, wheel), before
# whatever a developer's PATH puts first (a pyenv shim without wheel skips the pip test).
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 COMPONENTS Interpreter)
if(NOT Python3_Interpreter_FOUND)
  message(STATUS "python3 not found: the Python client's tests are skipped")
  return()
endif()

# Run from the source tree, as `PYTHONPATH=clients/python python3 -m uvdar` is documented to.
set(uvdar_py_env "PYTHONPATH=${CMAKE_CURRENT_SOURCE_DIR}:${CMAKE_CURRENT_SOURCE_DIR}/tests" "PYTHONDONTWRITEBYTECODE=1")
set(uvdar_py_tests ${CMAKE_CURRENT_SOURCE_DIR}/tests)

foreach(suite wire session auth json_lines sockets arrays)
  add_test(NAME PythonClient.Unit.${suite} COMMAND ${Python3_EXECUTABLE} -m unittest -v test_${suite}
    WORKING_DIRECTORY ${uvdar_py_tests})
  set_tests_properties(PythonClient.Unit.${suite} PROPERTIES ENVIRONMENT "${uvdar_py_env}" TIMEOUT 120)
endforeach()

# uvdar-listen --json and python3 -m uvdar listen --json on one real daemon: the same lines.
add_test(NAME PythonClient.MatchesUvdarListenLineByLine
  COMMAND ${Python3_EXECUTABLE} ${uvdar_py_tests}/compare_with_listen.py $<TARGET_FILE:uvdar-rx> $<TARGET_FILE:uvdar-listen>)
# ... and on frame reports no camera makes (NaN, infinities, extreme counters), from a fake daemon.
add_test(NAME PythonClient.MatchesUvdarListenOnCraftedReports
  COMMAND ${Python3_EXECUTABLE} ${uvdar_py_tests}/compare_crafted.py $<TARGET_FILE:uvdar-listen>)
# Protocol 1.2 against a real daemon with [auth] key_file: with the key the same lines as
# uvdar-listen --key-file; without it (or with another key) refused, reason 4, no report.
add_test(NAME PythonClient.AuthenticatesWithTheRealDaemon
  COMMAND ${Python3_EXECUTABLE} ${uvdar_py_tests}/compare_auth.py $<TARGET_FILE:uvdar-rx> $<TARGET_FILE:uvdar-listen>)
# The Python examples of docs/clients.md, run as written against the real daemon.
add_test(NAME PythonClient.DocsExamplesRun
  COMMAND ${Python3_EXECUTABLE} ${uvdar_py_tests}/docs_examples_test.py $<TARGET_FILE:uvdar-rx> ${PROJECT_SOURCE_DIR}/docs/clients.md)
# The asyncio client through a whole replay: every frame, the gap flag, the end of stream.
add_test(NAME PythonClient.ReplayEndsWithEndOfStream
  COMMAND ${Python3_EXECUTABLE} ${uvdar_py_tests}/replay_test.py $<TARGET_FILE:uvdar-rx>)
set_tests_properties(PythonClient.MatchesUvdarListenLineByLine PythonClient.MatchesUvdarListenOnCraftedReports
  PythonClient.AuthenticatesWithTheRealDaemon
  PythonClient.DocsExamplesRun PythonClient.ReplayEndsWithEndOfStream PROPERTIES ENVIRONMENT "${uvdar_py_env}" TIMEOUT 180)

# pip install into a fresh venv (offline); skipped without venv, setuptools or wheel.
add_test(NAME PythonClient.InstallsWithPip
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/pip_install_test.sh ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(PythonClient.InstallsWithPip PROPERTIES TIMEOUT 180 SKIP_RETURN_CODE 77)
