# The consumer project: find_package(nodtamp) against the installed package in a temporary prefix.
add_test(NAME install.consumer_project
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install/consumer_test.sh ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR})
set_tests_properties(install.consumer_project PROPERTIES LABELS install TIMEOUT 600)
