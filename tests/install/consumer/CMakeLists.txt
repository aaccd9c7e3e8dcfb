# A project outside the source tree that uses only the installed package.
cmake_minimum_required(VERSION 3.20)
project(nodtamp_consumer LANGUAGES CXX)
find_package(nodtamp CONFIG REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE nodtamp::nodtamp)
