# Every tests/<part>/<name>_test.cpp becomes one executable <part>_<name>_test, so parts can add tests without
# touching this file. These are the core's tests: they link nodtamp::nodtamp only, and a part's tests.cmake adds
# the component a test needs (nodtamp::fcl, nodtamp::nlopt, nodtamp::urdf). The world's tests are in world/tests/.
file(GLOB_RECURSE NODTAMP_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
foreach(test_source IN LISTS NODTAMP_TEST_SOURCES)
  get_filename_component(test_name ${test_source} NAME_WE)
  get_filename_component(test_dir ${test_source} DIRECTORY)
  get_filename_component(part ${test_dir} NAME)
  nodtamp_add_gtest(${part}_${test_name} ${test_source} ${part})
endforeach()

# Extra test registrations (consumer project, scripts) live beside the tests of their part.
file(GLOB NODTAMP_TEST_CMAKE CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/tests.cmake)
foreach(extra IN LISTS NODTAMP_TEST_CMAKE)
  include(${extra})
endforeach()
