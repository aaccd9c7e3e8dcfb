# The motion planner on the seeded tabletop and shelf problem set (a harness that prints a table).
add_executable(motion_suite ${CMAKE_CURRENT_LIST_DIR}/motion_suite.cpp)
target_link_libraries(motion_suite PRIVATE nodtamp::nodtamp nodtamp_project_flags)
