# urdf_paths: path length and clearance of a user's URDF arm (data/robots/six_axis_arm.*), a table-printing harness.
add_executable(urdf_paths ${CMAKE_CURRENT_SOURCE_DIR}/urdf_paths.cpp)
target_link_libraries(urdf_paths PRIVATE nodtamp::nodtamp nodtamp::urdf nodtamp_project_flags)
target_include_directories(urdf_paths PRIVATE ${PROJECT_SOURCE_DIR}/tests/motion)  # user_arm_scene.hpp, shared with the test
target_compile_definitions(urdf_paths PRIVATE NODTAMP_SOURCE_DATA_DIR="${NODTAMP_SOURCE_DATA_DIR}")
