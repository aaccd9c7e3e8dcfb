# The reference world: procedural mugs, bins, a tight cabinet, depth cameras, the FCL-checked executor, the four
# tasks, the demonstrations, and run_policy (observe, plan with the library, execute, evaluate). It uses the
# library as a user's own simulator would; the library never includes it. Target nodtamp::world (component
# "world" of the installed package); its tests, examples, benchmarks (table1) and the NDF training-data tool live
# beside it.
# A compiled library: the trials for the shipped fields are instantiated once (world/src/instantiations.cpp), the
# planner's in libnodtamp_instances, so that no world test, example or harness compiles the planner again.
# Record files of evaluation runs (evaluation/records.hpp) are JSON Lines, read and written with nlohmann/json.
find_package(nlohmann_json 3 REQUIRED)
add_library(nodtamp_world STATIC ${CMAKE_CURRENT_SOURCE_DIR}/src/instantiations.cpp)
add_library(nodtamp::world ALIAS nodtamp_world)
set_target_properties(nodtamp_world PROPERTIES EXPORT_NAME world POSITION_INDEPENDENT_CODE ON)
target_include_directories(nodtamp_world PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(nodtamp_world PUBLIC nodtamp nodtamp_instances fcl ccd nlohmann_json::nlohmann_json PRIVATE $<BUILD_INTERFACE:nodtamp_project_flags>)
install(TARGETS nodtamp_world EXPORT nodtamp_worldTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(EXPORT nodtamp_worldTargets NAMESPACE nodtamp:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/nodtamp)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

# The physics executor (world/include/nodtamp/world/physics): plans executed in MuJoCo, Debian's libmujoco-dev.
# Optional: built when MuJoCo is found (NODTAMP_WITH_MUJOCO=OFF leaves it out); target nodtamp::physics, component
# "physics" of the installed package. Its tests are world/tests/physics/<name>_test.cpp -> world_physics_<name>.
find_package(mujoco QUIET)
option(NODTAMP_WITH_MUJOCO "Build the MuJoCo executor of the reference world" ${mujoco_FOUND})
if(NODTAMP_WITH_MUJOCO)
  find_package(mujoco REQUIRED)
  add_library(nodtamp_physics INTERFACE)
  add_library(nodtamp::physics ALIAS nodtamp_physics)
  set_target_properties(nodtamp_physics PROPERTIES EXPORT_NAME physics)
  target_link_libraries(nodtamp_physics INTERFACE nodtamp_world mujoco::mujoco)
  target_compile_definitions(nodtamp_physics INTERFACE NODTAMP_WITH_MUJOCO=1)
  install(TARGETS nodtamp_physics EXPORT nodtamp_physicsTargets)
  install(EXPORT nodtamp_physicsTargets NAMESPACE nodtamp:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/nodtamp)
endif()

if(NODTAMP_BUILD_TESTS)
  # world/tests/<name>_test.cpp -> world_<name>_test, label "world".
  file(GLOB NODTAMP_WORLD_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/*_test.cpp)
  foreach(test_source IN LISTS NODTAMP_WORLD_TEST_SOURCES)
    get_filename_component(test_name ${test_source} NAME_WE)
    nodtamp_add_gtest(world_${test_name} ${test_source} world LINK nodtamp::world)
  endforeach()
  if(NODTAMP_WITH_MUJOCO)
    file(GLOB NODTAMP_PHYSICS_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/physics/*_test.cpp)
    foreach(test_source IN LISTS NODTAMP_PHYSICS_TEST_SOURCES)
      get_filename_component(test_name ${test_source} NAME_WE)
      nodtamp_add_gtest(world_physics_${test_name} ${test_source} world LINK nodtamp::physics)
    endforeach()
  endif()
  file(GLOB NODTAMP_WORLD_TEST_CMAKE CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/*.cmake)
  foreach(extra IN LISTS NODTAMP_WORLD_TEST_CMAKE)
    include(${extra})
  endforeach()
endif()

if(NODTAMP_BUILD_EXAMPLES)
  # world/examples/<name>.cpp -> <name>; world/tools/make_ndf_dataset (the NDF training data, docs/neural.md).
  file(GLOB NODTAMP_WORLD_EXAMPLE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/examples/*.cpp
       ${CMAKE_CURRENT_SOURCE_DIR}/tools/*.cpp)
  foreach(example_source IN LISTS NODTAMP_WORLD_EXAMPLE_SOURCES)
    get_filename_component(example_name ${example_source} NAME_WE)
    add_executable(${example_name} ${example_source})
    target_link_libraries(${example_name} PRIVATE nodtamp::world nodtamp_project_flags)
    if(NODTAMP_WITH_MUJOCO)  # table_clear_hard --executor mujoco
      target_link_libraries(${example_name} PRIVATE nodtamp::physics)
    endif()
    target_compile_definitions(${example_name} PRIVATE NODTAMP_SOURCE_DATA_DIR="${NODTAMP_SOURCE_DATA_DIR}")
    # Beside the core's examples: build/examples/<name>, as the README and scripts/demo say.
    set_target_properties(${example_name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/examples)
  endforeach()
endif()

if(NODTAMP_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_executable(world_bench ${CMAKE_CURRENT_SOURCE_DIR}/benchmarks/world_bench.cpp)
  target_link_libraries(world_bench PRIVATE nodtamp::world nodtamp_project_flags benchmark::benchmark
                        benchmark::benchmark_main)
  target_compile_definitions(world_bench PRIVATE NODTAMP_SOURCE_DATA_DIR="${NODTAMP_SOURCE_DATA_DIR}")
  include(${CMAKE_CURRENT_SOURCE_DIR}/benchmarks/table1.cmake)
  # Beside the core's benchmarks: build/benchmarks/<name>.
  set_target_properties(world_bench table1 PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/benchmarks)
endif()

