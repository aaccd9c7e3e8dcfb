# The paper's Table 1 for our world: N seeded trials per task and method (not a Google Benchmark).
add_executable(table1 ${CMAKE_CURRENT_LIST_DIR}/table1.cpp)
target_link_libraries(table1 PRIVATE nodtamp::world nodtamp_project_flags)
if(NODTAMP_WITH_MUJOCO)  # --executor mujoco
  target_link_libraries(table1 PRIVATE nodtamp::physics)
endif()
target_compile_definitions(table1 PRIVATE NODTAMP_SOURCE_DATA_DIR="${NODTAMP_SOURCE_DATA_DIR}")

# The CI-sized runs of the harness (the whole pipeline must still work) are the scenario suite: world/tests/scenarios.cmake.
