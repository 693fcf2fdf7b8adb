# uvdar_ros_bridge: the ROS 1 node (Debian 12's roscpp) that republishes the daemon's reports
# as UVDAR's topics. Built only where ROS is installed; plain CMake, no catkin workspace: the
# message headers are generated here with Debian's gencpp from the .msg files in msg/.
#
# Sets UVDAR_ROS_BRIDGE_BUILT (in the parent scope) for the test suite.

set(UVDAR_ROS_BRIDGE_BUILT OFF PARENT_SCOPE)
set(_ros_missing "")
pkg_check_modules(ROS QUIET IMPORTED_TARGET roscpp std_msgs geometry_msgs)
if(NOT ROS_FOUND)
  list(APPEND _ros_missing "roscpp/std_msgs/geometry_msgs (pkg-config)")
endif()
# gencpp's script runs under Debian's python (a pyenv or venv python does not see genmsg).
find_program(UVDAR_ROS_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(UVDAR_ROS_PYTHON)
  execute_process(COMMAND ${UVDAR_ROS_PYTHON} -c "import genmsg, gencpp" RESULT_VARIABLE _genmsg_rc OUTPUT_QUIET ERROR_QUIET)
  if(NOT _genmsg_rc EQUAL 0)
    list(APPEND _ros_missing "the genmsg/gencpp python modules")
  endif()
else()
  list(APPEND _ros_missing "/usr/bin/python3")
endif()
find_file(UVDAR_GENCPP_SCRIPT gen_cpp.py PATHS /usr/lib/gencpp NO_DEFAULT_PATH)
find_path(UVDAR_GENCPP_TEMPLATES msg.h.template PATHS /usr/share/gencpp NO_DEFAULT_PATH)
find_path(UVDAR_STD_MSGS_DIR Header.msg PATHS /usr/share/std_msgs/msg NO_DEFAULT_PATH)
find_path(UVDAR_GEOMETRY_MSGS_DIR Vector3.msg PATHS /usr/share/geometry_msgs/msg NO_DEFAULT_PATH)
foreach(_v UVDAR_GENCPP_SCRIPT UVDAR_GENCPP_TEMPLATES UVDAR_STD_MSGS_DIR UVDAR_GEOMETRY_MSGS_DIR)
  if(NOT ${_v})
    list(APPEND _ros_missing "${_v}")
  endif()
endforeach()
if(_ros_missing)
  list(JOIN _ros_missing ", " _ros_missing)
  message(STATUS "ROS bridge (clients/ros): not built, ROS 1 not found (missing: ${_ros_missing}). "
                 "Install it with tools/setup-deps.sh.")
  return()
endif()
message(STATUS "ROS bridge (clients/ros): building uvdar_ros_bridge against roscpp ${ROS_roscpp_VERSION}")

# One generated header per .msg, under <build>/clients/ros/include/<package>/<Name>.h.
set(_msg_include ${CMAKE_CURRENT_BINARY_DIR}/include)
set(_search_paths
  -Iuvdar_core:${CMAKE_CURRENT_SOURCE_DIR}/msg/uvdar_core
  -Iuvdar_rx:${CMAKE_CURRENT_SOURCE_DIR}/msg/uvdar_rx
  -Imrs_msgs:${CMAKE_CURRENT_SOURCE_DIR}/msg/mrs_msgs
  -Istd_msgs:${UVDAR_STD_MSGS_DIR}
  -Igeometry_msgs:${UVDAR_GEOMETRY_MSGS_DIR})
set(_generated "")
# A nested message changes its container's md5sum and definition: every generation step
# depends on them.
set(_nested_msgs ${CMAKE_CURRENT_SOURCE_DIR}/msg/uvdar_core/Point2DWithFloat.msg
                 ${CMAKE_CURRENT_SOURCE_DIR}/msg/uvdar_rx/NeighbourBearing.msg
                 ${CMAKE_CURRENT_SOURCE_DIR}/msg/mrs_msgs/PoseWithCovarianceIdentified.msg)
foreach(_pkg_msg uvdar_core/Point2DWithFloat uvdar_core/ImagePointsWithFloatStamped uvdar_core/RecMsg
                 uvdar_rx/NeighbourBearing uvdar_rx/NeighbourBearings
                 mrs_msgs/PoseWithCovarianceIdentified mrs_msgs/PoseWithCovarianceArrayStamped)
  get_filename_component(_pkg ${_pkg_msg} DIRECTORY)
  set(_msg ${CMAKE_CURRENT_SOURCE_DIR}/msg/${_pkg_msg}.msg)
  set(_header ${_msg_include}/${_pkg_msg}.h)
  add_custom_command(OUTPUT ${_header}
    COMMAND ${UVDAR_ROS_PYTHON} ${UVDAR_GENCPP_SCRIPT} ${_msg} -p ${_pkg} -o ${_msg_include}/${_pkg}
            -e ${UVDAR_GENCPP_TEMPLATES} ${_search_paths}
    DEPENDS ${_msg} ${_nested_msgs}
    COMMENT "gencpp ${_pkg_msg}.msg"
    VERBATIM)
  list(APPEND _generated ${_header})
endforeach()
# Python modules too (genpy), for rostopic echo/hz and rospy programs:
# PYTHONPATH=<build>/clients/ros/python. Optional: the node does not need them.
find_file(UVDAR_GENPY_SCRIPT genmsg_py.py PATHS /usr/lib/genpy NO_DEFAULT_PATH)
# (The modules import std_msgs' and geometry_msgs' Python messages.)
execute_process(COMMAND ${UVDAR_ROS_PYTHON} -c "import genpy, std_msgs.msg, geometry_msgs.msg"
  RESULT_VARIABLE _genpy_rc OUTPUT_QUIET ERROR_QUIET)
set(_py_out ${CMAKE_CURRENT_BINARY_DIR}/python)
if(UVDAR_GENPY_SCRIPT AND _genpy_rc EQUAL 0)
  foreach(_pkg uvdar_core uvdar_rx mrs_msgs)
    file(GLOB _pkg_msgs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/msg/${_pkg}/*.msg)
    set(_pkg_py "")
    foreach(_msg ${_pkg_msgs})
      get_filename_component(_name ${_msg} NAME_WE)
      add_custom_command(OUTPUT ${_py_out}/${_pkg}/msg/_${_name}.py
        COMMAND ${UVDAR_ROS_PYTHON} ${UVDAR_GENPY_SCRIPT} ${_msg} -p ${_pkg} -o ${_py_out}/${_pkg}/msg ${_search_paths}
        DEPENDS ${_msg} ${_nested_msgs}
        COMMENT "genpy ${_pkg}/${_name}.msg"
        VERBATIM)
      list(APPEND _pkg_py ${_py_out}/${_pkg}/msg/_${_name}.py)
    endforeach()
    # --initpy imports every module it finds in msg/: it runs after them.
    add_custom_command(OUTPUT ${_py_out}/${_pkg}/msg/__init__.py ${_py_out}/${_pkg}/__init__.py
      COMMAND ${UVDAR_ROS_PYTHON} ${UVDAR_GENPY_SCRIPT} --initpy -p ${_pkg} -o ${_py_out}/${_pkg}/msg
      COMMAND ${CMAKE_COMMAND} -E touch ${_py_out}/${_pkg}/__init__.py
      DEPENDS ${_pkg_py}
      VERBATIM)
    list(APPEND _generated ${_pkg_py} ${_py_out}/${_pkg}/msg/__init__.py ${_py_out}/${_pkg}/__init__.py)
  endforeach()
  set(UVDAR_ROS_PYTHONPATH ${_py_out} PARENT_SCOPE)
else()
  message(STATUS "ROS bridge (clients/ros): no Python message modules (genpy, std_msgs or geometry_msgs "
                 "for ${UVDAR_ROS_PYTHON} not found); rostopic echo will not decode them")
endif()
add_custom_target(uvdar_ros_messages DEPENDS ${_generated})

add_library(uvdar_ros_bridge_core STATIC bridge_params.cpp frame_messages.cpp)
add_dependencies(uvdar_ros_bridge_core uvdar_ros_messages)
# ROS headers are not -Wconversion/-Wshadow clean: include them as system headers.
target_include_directories(uvdar_ros_bridge_core SYSTEM PUBLIC ${_msg_include} ${ROS_INCLUDE_DIRS})
target_link_libraries(uvdar_ros_bridge_core PUBLIC uvdar_protocol PkgConfig::ROS)

add_executable(uvdar_ros_bridge uvdar_ros_bridge.cpp)
target_link_libraries(uvdar_ros_bridge PRIVATE uvdar_ros_bridge_core)

set(UVDAR_ROS_BRIDGE_BUILT ON PARENT_SCOPE)
set(UVDAR_ROS_PYTHON ${UVDAR_ROS_PYTHON} PARENT_SCOPE)
