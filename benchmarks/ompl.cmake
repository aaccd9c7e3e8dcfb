# OMPL side-by-side comparison (benchmarks only: the library never depends on OMPL). Debian: libompl-dev.
find_package(ompl QUIET)
if(ompl_FOUND OR OMPL_FOUND)
  # Link libompl itself only: Debian's OMPL_LIBRARIES also names the boost development symlinks, which are not
  # installed with the runtime packages; libompl.so brings its own boost dependencies.
  find_library(NODTAMP_OMPL_LIBRARY NAMES ompl HINTS ${OMPL_LIBRARY_DIRS})
  add_executable(motion_compare ${CMAKE_CURRENT_LIST_DIR}/motion_compare.cpp)
  target_include_directories(motion_compare SYSTEM PRIVATE ${OMPL_INCLUDE_DIRS})
  target_link_libraries(motion_compare PRIVATE nodtamp::fcl nodtamp_project_flags ${NODTAMP_OMPL_LIBRARY})
else()
  message(STATUS "OMPL not found: the motion_compare benchmark (OMPL RRTConnect side by side) is skipped")
endif()
