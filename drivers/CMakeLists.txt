add_library(uvdar_drivers backend_registry.cpp recording.cpp recorder.cpp replay_camera.cpp)
target_include_directories(uvdar_drivers PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(uvdar_drivers PUBLIC uvdar_pipeline tomlplusplus::tomlplusplus)
