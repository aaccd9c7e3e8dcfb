# The scenario suite (ctest -L scenarios): the harness, table1, runs the whole pipeline (demonstrations -> skills ->
# observe -> plan -> execute -> evaluate) of Ours on each task for 10 seeds it was not tuned on (2000-2009; the
# harness's evaluation seeds are 1000-1049), and each entry fails below a success rate (table1 exits 3 when a cell
# falls below --min-success-rate). One more entry checks the paper's ablation ordering on TableClearHard.
# It replaces table1.ci_sized_run (MugPicking, 3 trials, >= 0.6) and table1.ci_sized_cabinet (MugInsertion, 4
# trials, >= 0.25).
#
# Each rate is what Ours measured on seeds 2000-2009 (`table1 --trials 10 --methods Ours --seed 2000`, at the commit
# this file was written for: MugPicking 9, MugInsertion 8, TableClear 9, TableClearHard 7 of 10) less a margin of 2
# trials, so that a change of which seeds fail passes and a change that loses seeds fails. For comparison, the
# harness's 50-trial rates on 1000-1049 are 96/98/96/90%.
#
# The ablation check: Ours(-SR) (no skill reasoning: seeded random skill plans) must succeed on fewer of the same
# seeds than Ours (paper Table 1: 10% vs 80%; measured 2 vs 7 of 10, a margin of 5). table1 states one rate per
# cell, so this file doubles as the check's script: `cmake -DTABLE1=<table1> -DCSV=<file> -P scenarios.cmake` runs
# both methods on TableClearHard and compares the counts in the CSV.

if(CMAKE_SCRIPT_MODE_FILE)
  # Script mode: the ablation check.
  foreach(required TABLE1 CSV)
    if(NOT DEFINED ${required})
      message(FATAL_ERROR "scenarios.cmake: -D${required}=... is required")
    endif()
  endforeach()
  execute_process(COMMAND ${TABLE1} --trials 10 --tasks TableClearHard --methods "Ours(-SR),Ours" --seed 2000 --quiet
                          --csv ${CSV}
                  RESULT_VARIABLE status)
  if(NOT status EQUAL 0)
    message(FATAL_ERROR "scenarios.cmake: table1 exited with ${status}")
  endif()
  file(STRINGS ${CSV} rows REGEX "^TableClearHard,")
  foreach(row IN LISTS rows)
    # task,method,field,trials,successes,success_rate,median_plan_ms
    string(REPLACE "," ";" cells "${row}")
    list(GET cells 1 method)
    list(GET cells 4 successes)
    if(method STREQUAL "Ours")
      set(ours ${successes})
    elseif(method STREQUAL "Ours(-SR)")
      set(without_skill_reasoning ${successes})
    endif()
  endforeach()
  if(NOT DEFINED ours OR NOT DEFINED without_skill_reasoning)
    message(FATAL_ERROR "scenarios.cmake: ${CSV} lacks a TableClearHard row for Ours or Ours(-SR)")
  endif()
  message(STATUS "TableClearHard seeds 2000-2009: Ours ${ours} of 10, Ours(-SR) ${without_skill_reasoning} of 10")
  if(NOT without_skill_reasoning LESS ours)
    message(FATAL_ERROR "scenarios.cmake: Ours(-SR) (${without_skill_reasoning} of 10) is not below Ours (${ours} of 10) "
                        "on TableClearHard: the paper's ordering does not hold")
  endif()
  return()
endif()

# Included by world/CMakeLists.txt with the tests, before the benchmarks' block defines table1: the entries are
# registered at the end of the directory, where table1 exists when NODTAMP_BUILD_BENCHMARKS is on.
set(NODTAMP_SCENARIOS_SCRIPT ${CMAKE_CURRENT_LIST_FILE})
function(nodtamp_add_scenarios)
  if(NOT TARGET table1)
    return()
  endif()
  # task -> minimum success rate over seeds 2000-2009 (see the top of this file).
  set(scenario_rates MugPicking 0.7 MugInsertion 0.6 TableClear 0.7 TableClearHard 0.5)
  while(scenario_rates)
    list(POP_FRONT scenario_rates task rate)
    add_test(NAME scenarios.${task}
             COMMAND table1 --trials 10 --tasks ${task} --methods Ours --seed 2000 --quiet --min-success-rate ${rate}
                     --csv ${CMAKE_CURRENT_BINARY_DIR}/scenarios_${task}.csv)
    set_tests_properties(scenarios.${task} PROPERTIES LABELS scenarios TIMEOUT 600)
  endwhile()
  add_test(NAME scenarios.TableClearHard_without_skill_reasoning_is_worse
           COMMAND ${CMAKE_COMMAND} -DTABLE1=$<TARGET_FILE:table1>
                   -DCSV=${CMAKE_CURRENT_BINARY_DIR}/scenarios_ablation.csv -P ${NODTAMP_SCENARIOS_SCRIPT})
  set_tests_properties(scenarios.TableClearHard_without_skill_reasoning_is_worse PROPERTIES LABELS scenarios TIMEOUT 600)
endfunction()
cmake_language(DEFER CALL nodtamp_add_scenarios)
