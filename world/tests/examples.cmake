# Every world example runs with a small setting and must exit with status 0 (a failed trial in the reference world
# is a printed result, not an error). Outputs (pictures, demonstration and library files) go to a scratch folder.
if(NODTAMP_BUILD_EXAMPLES)
  set(NODTAMP_WORLD_EXAMPLE_OUT ${CMAKE_CURRENT_BINARY_DIR}/examples_out)
  file(MAKE_DIRECTORY ${NODTAMP_WORLD_EXAMPLE_OUT})
  function(nodtamp_add_world_example_test example)
    add_test(NAME examples.${example} COMMAND $<TARGET_FILE:${example}> ${ARGN}
             WORKING_DIRECTORY ${NODTAMP_WORLD_EXAMPLE_OUT})
    set_tests_properties(examples.${example} PROPERTIES LABELS "examples;world" TIMEOUT 120)
  endfunction()
  nodtamp_add_world_example_test(mug_picking --seed 1 --out ${NODTAMP_WORLD_EXAMPLE_OUT})
  nodtamp_add_world_example_test(table_clear --seed 1 --out ${NODTAMP_WORLD_EXAMPLE_OUT})
  nodtamp_add_world_example_test(table_clear_hard --seed 0 --out ${NODTAMP_WORLD_EXAMPLE_OUT})
  nodtamp_add_world_example_test(record_demo --out ${NODTAMP_WORLD_EXAMPLE_OUT})
  if(NODTAMP_WITH_MUJOCO)  # the main example executed in physics
    add_test(NAME examples.table_clear_hard_mujoco
             COMMAND $<TARGET_FILE:table_clear_hard> --seed 0 --executor mujoco --out ${NODTAMP_WORLD_EXAMPLE_OUT}/mujoco
             WORKING_DIRECTORY ${NODTAMP_WORLD_EXAMPLE_OUT})
    set_tests_properties(examples.table_clear_hard_mujoco PROPERTIES LABELS "examples;world" TIMEOUT 120)
  endif()
endif()
