# A project outside the source tree that uses the installed physics component (MuJoCo through the installed config).
cmake_minimum_required(VERSION 3.20)
project(nodtamp_consumer_physics LANGUAGES CXX)
find_package(nodtamp CONFIG REQUIRED COMPONENTS physics)
add_executable(consumer_physics main.cpp)
target_link_libraries(consumer_physics PRIVATE nodtamp::physics)
target_compile_features(consumer_physics PRIVATE cxx_std_20)
