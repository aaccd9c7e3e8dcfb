# Every examples/<name>.cpp is one example program.
file(GLOB NODTAMP_EXAMPLE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(example_source IN LISTS NODTAMP_EXAMPLE_SOURCES)
  get_filename_component(example_name ${example_source} NAME_WE)
  add_executable(${example_name} ${example_source})
  target_link_libraries(${example_name} PRIVATE nodtamp::nodtamp nodtamp_project_flags)
  target_compile_definitions(${example_name} PRIVATE NODTAMP_SOURCE_DATA_DIR="${NODTAMP_SOURCE_DATA_DIR}")
endforeach()
# The URDF example loads its arm through the urdf component (urdfdom).
target_link_libraries(urdf_arm PRIVATE nodtamp::urdf)
