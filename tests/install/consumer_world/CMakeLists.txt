# A project outside the source tree that uses the installed world component (and through it the core).
cmake_minimum_required(VERSION 3.20)
project(nodtamp_consumer_world LANGUAGES CXX)
find_package(nodtamp CONFIG REQUIRED COMPONENTS world)
add_executable(consumer_world main.cpp)
target_link_libraries(consumer_world PRIVATE nodtamp::world)
target_compile_definitions(consumer_world PRIVATE NODTAMP_DEMOS_DIR="${NODTAMP_DEMOS_DIR}")
