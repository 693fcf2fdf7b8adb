add_library(uvdar_drivers backend_registry.cpp recording.cpp recorder.cpp replay_camera.cpp edge_frame_pairer.cpp
            device_clock_map.cpp)
target_include_directories(uvdar_drivers PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(uvdar_drivers PUBLIC uvdar_pipeline tomlplusplus::tomlplusplus)

# Hardware backends, one library each, so a test links only the one it exercises.
pkg_check_modules(GPIOD REQUIRED IMPORTED_TARGET libgpiod)
pkg_check_modules(ARAVIS REQUIRED IMPORTED_TARGET aravis-0.8)
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)

add_library(uvdar_drivers_gpio gpio/gpio_clock.cpp gpio/trigger_output.cpp gpio/gpiod_v1.cpp gpio/gpio_backend.cpp)
target_link_libraries(uvdar_drivers_gpio PUBLIC uvdar_drivers PRIVATE PkgConfig::GPIOD)

add_library(uvdar_drivers_usb usb/usb_devices.cpp)
target_link_libraries(uvdar_drivers_usb PUBLIC uvdar_drivers PRIVATE PkgConfig::LIBUSB)

add_library(uvdar_drivers_aravis aravis/aravis_camera.cpp aravis/receive_buffer.cpp)
target_link_libraries(uvdar_drivers_aravis PUBLIC uvdar_drivers PRIVATE uvdar_drivers_usb PkgConfig::ARAVIS)

add_library(uvdar_drivers_v4l2 v4l2/v4l2_io.cpp v4l2/v4l2_camera.cpp)
target_link_libraries(uvdar_drivers_v4l2 PUBLIC uvdar_drivers)

# The USB 2.0 mvBlueFOX-MLC speaks Matrix Vision's own protocol: only their proprietary
# mvIMPACT Acquire SDK drives it, and Debian does not ship it. The seam is documented in
# drivers/mvimpact/README.md; a backend there is built only where the SDK is found.
find_path(MVIMPACT_INCLUDE_DIR mvIMPACT_CPP/mvIMPACT_acquire.h PATHS /opt/mvIMPACT_Acquire)
if(MVIMPACT_INCLUDE_DIR AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/mvimpact/mvimpact_camera.cpp)
  message(STATUS "mvIMPACT Acquire found: building the mvBlueFOX (USB 2.0) backend")
  add_library(uvdar_drivers_mvimpact mvimpact/mvimpact_camera.cpp)
  target_include_directories(uvdar_drivers_mvimpact PRIVATE ${MVIMPACT_INCLUDE_DIR})
  target_link_libraries(uvdar_drivers_mvimpact PUBLIC uvdar_drivers)
else()
  message(STATUS "no mvBlueFOX USB 2.0 backend (needs mvIMPACT Acquire and drivers/mvimpact/mvimpact_camera.cpp; the USB3 mvBlueFOX3 works through Aravis)")
endif()
