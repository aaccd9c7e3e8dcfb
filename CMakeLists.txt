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

option(NODTAMP_BUILD_WORLD "Build the reference world component (nodtamp::world, needs FCL)" ON)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(NLopt REQUIRED)
find_package(fcl REQUIRED)
find_package(ccd REQUIRED)
find_package(urdfdom REQUIRED)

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
# The core: every header under include/nodtamp/ but the three below; needs Eigen only.
add_library(nodtamp INTERFACE)
add_library(nodtamp::nodtamp ALIAS nodtamp)
target_compile_features(nodtamp INTERFACE cxx_std_20)
target_include_directories(nodtamp INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(nodtamp INTERFACE Eigen3::Eigen)

# Components: one INTERFACE target each, exported as nodtamp::<component> (find_package(... COMPONENTS ...)).
#   nlopt: robot/ik_nlopt.hpp (solve_ik_nlopt)      fcl: collision/fcl_checker.hpp (FclChecker)
#   urdf: robot/urdf_arm.hpp (UrdfArm)               world: the reference world (world/include/nodtamp/world/)
function(nodtamp_add_component name)
  add_library(nodtamp_${name} INTERFACE)
  add_library(nodtamp::${name} ALIAS nodtamp_${name})
  set_target_properties(nodtamp_${name} PROPERTIES EXPORT_NAME ${name})
  target_link_libraries(nodtamp_${name} INTERFACE nodtamp ${ARGN})
endfunction()
nodtamp_add_component(nlopt NLopt::nlopt)
nodtamp_add_component(fcl fcl ccd)
nodtamp_add_component(urdf urdfdom::urdfdom_model)

# Optional compiled library: the heavy templates instantiated for the shipped types (nodtamp/instantiations/
# panda.hpp declares them). A user who includes that header and links nodtamp::instances compiles them never.
option(NODTAMP_BUILD_INSTANCES "Build libnodtamp_instances (explicit instantiations for PandaArm and the shipped fields)" ON)
if(NODTAMP_BUILD_INSTANCES OR NODTAMP_BUILD_WORLD)
  add_library(nodtamp_instances STATIC src/instantiations_panda_motion.cpp src/instantiations_panda_analytic.cpp
              src/instantiations_panda_neural.cpp)
  add_library(nodtamp::instances ALIAS nodtamp_instances)
  set_target_properties(nodtamp_instances PROPERTIES EXPORT_NAME instances POSITION_INDEPENDENT_CODE ON)
  target_link_libraries(nodtamp_instances PUBLIC nodtamp PRIVATE $<BUILD_INTERFACE:nodtamp_project_flags>)
  install(TARGETS nodtamp_instances EXPORT nodtamp_instancesTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(EXPORT nodtamp_instancesTargets NAMESPACE nodtamp:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/nodtamp)
endif()

install(TARGETS nodtamp EXPORT nodtampTargets)
install(EXPORT nodtampTargets NAMESPACE nodtamp:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/nodtamp)
foreach(component IN ITEMS nlopt fcl urdf)
  install(TARGETS nodtamp_${component} EXPORT nodtamp_${component}Targets)
  install(EXPORT nodtamp_${component}Targets NAMESPACE nodtamp:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/nodtamp)
endforeach()
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
set(NODTAMP_INSTALL_DATA_DIR ${CMAKE_INSTALL_DATADIR}/nodtamp)
configure_package_config_file(cmake/nodtampConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/nodtampConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/nodtamp
  PATH_VARS NODTAMP_INSTALL_DATA_DIR)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/nodtampConfigVersion.cmake
  COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/nodtampConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/nodtampConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/nodtamp)
install(DIRECTORY data/ DESTINATION ${NODTAMP_INSTALL_DATA_DIR})

set(NODTAMP_SOURCE_DATA_DIR ${CMAKE_CURRENT_SOURCE_DIR}/data)
set(NODTAMP_TEST_DATA_DIR ${CMAKE_CURRENT_SOURCE_DIR}/tests/data)

if(NODTAMP_BUILD_TESTS)
  enable_testing()
  include(cmake/nodtampTesting.cmake)
  add_subdirectory(tests)
endif()
if(NODTAMP_BUILD_WORLD)
  add_subdirectory(world)
elseif(NODTAMP_BUILD_TESTS)
  # The world's record files and trial runner are header-only (no world library, no FCL): their test builds without
  # the world, so that the sanitizer build (NODTAMP_BUILD_WORLD=OFF) runs the record parser too.
  find_package(nlohmann_json 3 REQUIRED)
  nodtamp_add_gtest(world_records_test ${PROJECT_SOURCE_DIR}/world/tests/records_test.cpp world LINK nlohmann_json::nlohmann_json)
  target_include_directories(world_records_test PRIVATE ${PROJECT_SOURCE_DIR}/world/include)
endif()
if(NODTAMP_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(NODTAMP_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
