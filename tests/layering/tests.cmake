# The layering of docs/architecture.md: no folder cycle, the core never includes the world or names the Panda
# outside robot/, and every header compiles alone with its own target's include path (check_layering.py).
find_program(NODTAMP_LAYERING_PYTHON NAMES python3)
if(NODTAMP_LAYERING_PYTHON)
  add_test(NAME layering.headers_alone_and_no_cycles
           COMMAND ${NODTAMP_LAYERING_PYTHON} ${CMAKE_CURRENT_LIST_DIR}/check_layering.py ${PROJECT_SOURCE_DIR}
                   ${CMAKE_CXX_COMPILER} 2)
  # The longest test of the suite: a high COST makes ctest start it first instead of last.
  set_tests_properties(layering.headers_alone_and_no_cycles PROPERTIES LABELS layering TIMEOUT 900 COST 10000)
endif()
