add_library(uvdar_fakes fake_clock.cpp scene.cpp psf.cpp variant.cpp frame_renderer.cpp led_snr.cpp fake_camera.cpp scenario.cpp fake_gpio.cpp fake_v4l2.cpp)
target_include_directories(uvdar_fakes PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(uvdar_fakes PUBLIC uvdar_drivers uvdar_drivers_gpio uvdar_drivers_v4l2 uvdar_pipeline Eigen3::Eigen tomlplusplus::tomlplusplus)
