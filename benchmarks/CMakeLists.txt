find_package(benchmark REQUIRED)
# Every benchmarks/<name>_bench.cpp is a Google Benchmark executable; other harnesses register in benchmarks/*.cmake.
file(GLOB NODTAMP_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
foreach(bench_source IN LISTS NODTAMP_BENCH_SOURCES)
  get_filename_component(bench_name ${bench_source} NAME_WE)
  add_executable(${bench_name} ${bench_source})
  # Benchmarks compare against the components (FclChecker, NLopt IK): they link them all.
  target_link_libraries(${bench_name} PRIVATE nodtamp::nodtamp nodtamp::fcl nodtamp::nlopt nodtamp_project_flags
                        benchmark::benchmark benchmark::benchmark_main)
  target_compile_definitions(${bench_name} PRIVATE NODTAMP_SOURCE_DATA_DIR="${NODTAMP_SOURCE_DATA_DIR}")
endforeach()
file(GLOB NODTAMP_BENCH_CMAKE CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(extra IN LISTS NODTAMP_BENCH_CMAKE)
  include(${extra})
endforeach()
