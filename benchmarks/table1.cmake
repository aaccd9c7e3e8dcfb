# The paper's Table 1 for our world: N seeded trials per task and method (not a Google Benchmark).
add_executable(table1 ${CMAKE_CURRENT_SOURCE_DIR}/table1.cpp)
target_link_libraries(table1 PRIVATE nodtamp::nodtamp nodtamp_project_flags)
target_compile_definitions(table1 PRIVATE NODTAMP_SOURCE_DATA_DIR="${NODTAMP_SOURCE_DATA_DIR}")

# A CI-sized run of the harness: the whole pipeline (demonstrations -> skills -> plan -> execute) must still work.
if(NODTAMP_BUILD_TESTS)
  add_test(NAME table1.ci_sized_run
           COMMAND table1 --trials 3 --tasks MugPicking --methods Ours --seed 1000 --quiet --min-success-rate 0.6
                   --csv ${CMAKE_CURRENT_BINARY_DIR}/table1_ci.csv)
  set_tests_properties(table1.ci_sized_run PROPERTIES LABELS policy TIMEOUT 600)
  # The cabinet (handle grasp, hand-anchored insertion through the tight opening): 2 of these 4 seeds succeed.
  add_test(NAME table1.ci_sized_cabinet
           COMMAND table1 --trials 4 --tasks MugInsertion --methods Ours --seed 1000 --quiet --min-success-rate 0.25
                   --csv ${CMAKE_CURRENT_BINARY_DIR}/table1_ci_cabinet.csv)
  set_tests_properties(table1.ci_sized_cabinet PROPERTIES LABELS policy TIMEOUT 600)
endif()
