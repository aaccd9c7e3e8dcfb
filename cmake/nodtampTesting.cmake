find_package(GTest REQUIRED)
include(GoogleTest)

# The tests that run again under the sanitizers (tests/sanitizer_tests.txt) carry the extra label "sanitize".
file(STRINGS ${PROJECT_SOURCE_DIR}/tests/sanitizer_tests.txt NODTAMP_SANITIZER_TESTS REGEX "^[a-z]")
# One target that builds them all, so that `cmake --build --target nodtamp_sanitizer_tests -j N` compiles them in
# parallel (several --target names are built one after another by the Makefile generator).
add_custom_target(nodtamp_sanitizer_tests)
# scripts/tsan builds the tests it names (NODTAMP_TSAN_TESTS, a list of target names) through one target as well.
set(NODTAMP_TSAN_TESTS "" CACHE STRING "Test targets that target nodtamp_tsan_tests builds (scripts/tsan)")
add_custom_target(nodtamp_tsan_tests)
# A name in the list that no test target carries would drop out of the sanitizer pass unnoticed: fail instead.
function(nodtamp_check_sanitizer_tests)
  foreach(target IN LISTS NODTAMP_SANITIZER_TESTS)
    if(NOT TARGET ${target})
      message(FATAL_ERROR "tests/sanitizer_tests.txt names '${target}', which is not a test target")
    endif()
  endforeach()
  foreach(target IN LISTS NODTAMP_TSAN_TESTS)
    if(NOT TARGET ${target})
      message(FATAL_ERROR "NODTAMP_TSAN_TESTS names '${target}', which is not a test target")
    endif()
  endforeach()
endfunction()
cmake_language(DEFER DIRECTORY ${PROJECT_SOURCE_DIR} CALL nodtamp_check_sanitizer_tests)

# nodtamp_add_gtest(<target> <source> <label> [LINK targets...]): one GoogleTest executable of our own, registered
# test by test with ctest under <label>. Used by tests/ (the core) and world/tests/ (the reference world).
function(nodtamp_add_gtest target source label)
  cmake_parse_arguments(ARG "" "" "LINK" ${ARGN})
  add_executable(${target} ${source})
  target_link_libraries(${target} PRIVATE nodtamp::nodtamp ${ARG_LINK} nodtamp_project_flags GTest::gtest
                        GTest::gtest_main)
  target_compile_definitions(${target} PRIVATE
    NODTAMP_TEST_DATA_DIR="${NODTAMP_TEST_DATA_DIR}" NODTAMP_SOURCE_DATA_DIR="${NODTAMP_SOURCE_DATA_DIR}"
    NODTAMP_SHARED_REFERENCE_DIR="${PROJECT_SOURCE_DIR}/../shared/reference")
  set(labels ${label})
  if(target IN_LIST NODTAMP_SANITIZER_TESTS)
    list(APPEND labels sanitize)
    add_dependencies(nodtamp_sanitizer_tests ${target})
  endif()
  if(target IN_LIST NODTAMP_TSAN_TESTS)
    add_dependencies(nodtamp_tsan_tests ${target})
  endif()
  # The labels are set by a script that ctest reads after the discovered tests: gtest_discover_tests's PROPERTIES
  # flattens a list value, so a second label would become a property name and be lost.
  gtest_discover_tests(${target} DISCOVERY_TIMEOUT 60 TEST_LIST ${target}_TESTS)
  set(label_script ${CMAKE_CURRENT_BINARY_DIR}/${target}_labels.cmake)
  file(WRITE ${label_script}
       "if(DEFINED ${target}_TESTS)\n  set_tests_properties(\${${target}_TESTS} PROPERTIES LABELS \"${labels}\")\nendif()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${label_script})
endfunction()
