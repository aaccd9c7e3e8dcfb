# Every core example runs with a small setting and must exit with status 0 (the world's examples register in
# world/tests/examples.cmake). They exist only with NODTAMP_BUILD_EXAMPLES; their outputs go to a scratch folder in
# the build tree.
if(NODTAMP_BUILD_EXAMPLES)
  set(NODTAMP_EXAMPLE_OUT ${CMAKE_CURRENT_BINARY_DIR}/examples_out)
  file(MAKE_DIRECTORY ${NODTAMP_EXAMPLE_OUT})
  function(nodtamp_add_example_test example)
    add_test(NAME examples.${example} COMMAND $<TARGET_FILE:${example}> ${ARGN} WORKING_DIRECTORY ${NODTAMP_EXAMPLE_OUT})
    set_tests_properties(examples.${example} PROPERTIES LABELS examples TIMEOUT 120)
  endfunction()
  nodtamp_add_example_test(custom_robot --seed 0)
  nodtamp_add_example_test(custom_field --seed 0)
  nodtamp_add_example_test(peg_in_hole --out ${NODTAMP_EXAMPLE_OUT})
  nodtamp_add_example_test(arm_ik)
  nodtamp_add_example_test(urdf_arm --seed 0)
endif()
