cmake_minimum_required(VERSION 3.20)
project(nodtamp VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Header-only NOD-TAMP: neural-object-descriptor skills, skill search and motion planning")

option(NODTAMP_BUILD_TESTS "Build the tests" ${PROJECT_IS_TOP_LEVEL})
option(NODTAMP_BUILD_EXAMPLES "Build the examples" ${PROJECT_IS_TOP_LEVEL})
option(NODTAMP_BUILD_BENCHMARKS "Build the benchmarks and the table1 harness" ${PROJECT_IS_TOP_LEVEL})
option(NODTAMP_SANITIZE "Build our own targets with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(NODTAMP_WARNINGS_AS_ERRORS "Treat warnings as errors in our own targets" ON)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(fcl REQUIRED)
find_package(ccd REQUIRED)
find_package(NLopt REQUIRED)

add_library(nodtamp INTERFACE)
add_library(nodtamp::nodtamp ALIAS nodtamp)
target_compile_features(nodtamp INTERFACE cxx_std_20)
target_include_directories(nodtamp INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(nodtamp INTERFACE Eigen3::Eigen fcl ccd NLopt::nlopt)

install(TARGETS nodtamp EXPORT nodtampTargets)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT nodtampTargets NAMESPACE nodtamp:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/nodtamp)
configure_package_config_file(cmake/nodtampConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/nodtampConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/nodtamp)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/nodtampConfigVersion.cmake
  COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/nodtampConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/nodtampConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/nodtamp)
install(DIRECTORY data/ DESTINATION ${CMAKE_INSTALL_DATADIR}/nodtamp OPTIONAL)

# Flags for our own targets only (the INTERFACE target imposes nothing on consumers).
add_library(nodtamp_project_flags INTERFACE)
target_compile_options(nodtamp_project_flags INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
  $<$<BOOL:${NODTAMP_WARNINGS_AS_ERRORS}>:-Werror>
  # GCC 12 reports Eigen's dynamic storage inside aggregates as maybe-uninitialized (a known false positive).
  $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
if(NODTAMP_SANITIZE)
  target_compile_options(nodtamp_project_flags INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(nodtamp_project_flags INTERFACE -fsanitize=address,undefined)
endif()
set(NODTAMP_SOURCE_DATA_DIR ${CMAKE_CURRENT_SOURCE_DIR}/data)
set(NODTAMP_TEST_DATA_DIR ${CMAKE_CURRENT_SOURCE_DIR}/tests/data)

if(NODTAMP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(NODTAMP_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(NODTAMP_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
