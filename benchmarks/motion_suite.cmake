# The motion planner on the seeded tabletop and shelf problem set (a harness that prints a table).
add_executable(motion_suite ${CMAKE_CURRENT_LIST_DIR}/motion_suite.cpp)
target_link_libraries(motion_suite PRIVATE nodtamp::nodtamp nodtamp_project_flags)
# The sphere cage of panda.md, planned from many seeds (a harness that prints a table).
add_executable(motion_cage ${CMAKE_CURRENT_LIST_DIR}/motion_cage.cpp)
target_link_libraries(motion_cage PRIVATE nodtamp::nodtamp nodtamp_project_flags)
