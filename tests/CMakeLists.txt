find_package(GTest REQUIRED)
include(GoogleTest)

# Every tests/<part>/<name>_test.cpp becomes one executable, so parts can add tests without touching this file.
file(GLOB_RECURSE NODTAMP_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
foreach(test_source IN LISTS NODTAMP_TEST_SOURCES)
  get_filename_component(test_name ${test_source} NAME_WE)
  get_filename_component(test_dir ${test_source} DIRECTORY)
  get_filename_component(part ${test_dir} NAME)
  set(target ${part}_${test_name})
  add_executable(${target} ${test_source})
  target_link_libraries(${target} PRIVATE nodtamp::nodtamp nodtamp_project_flags GTest::gtest GTest::gtest_main)
  target_compile_definitions(${target} PRIVATE
    NODTAMP_TEST_DATA_DIR="${NODTAMP_TEST_DATA_DIR}" NODTAMP_SOURCE_DATA_DIR="${NODTAMP_SOURCE_DATA_DIR}"
    NODTAMP_SHARED_REFERENCE_DIR="${CMAKE_SOURCE_DIR}/../shared/reference")
  gtest_discover_tests(${target} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${part})
endforeach()

# Extra test registrations (consumer project, scripts) live beside the tests of their part.
file(GLOB NODTAMP_TEST_CMAKE CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/tests.cmake)
foreach(extra IN LISTS NODTAMP_TEST_CMAKE)
  include(${extra})
endforeach()
