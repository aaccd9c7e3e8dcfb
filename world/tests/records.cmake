# table1's per-trial records with real trials: shards, --jobs and merging (table1_records_test.sh), and the same as a
# Slurm array job on a single-node Slurm that the test starts and stops (slurm/table1_array_test.sh; label "slurm";
# skipped, exit 77, when not run as root). Registered at the end of the directory, where table1 exists.
function(nodtamp_add_record_tests)
  if(NOT TARGET table1)
    return()
  endif()
  add_test(NAME table1.records COMMAND bash ${CMAKE_CURRENT_FUNCTION_LIST_DIR}/table1_records_test.sh $<TARGET_FILE:table1>)
  set_tests_properties(table1.records PROPERTIES LABELS "world;records" TIMEOUT 900)
  add_test(NAME table1.slurm_array COMMAND bash ${CMAKE_CURRENT_FUNCTION_LIST_DIR}/slurm/table1_array_test.sh $<TARGET_FILE:table1>)
  set_tests_properties(table1.slurm_array PROPERTIES LABELS "world;slurm" TIMEOUT 900 SKIP_RETURN_CODE 77)
endfunction()
cmake_language(DEFER CALL nodtamp_add_record_tests)
