# A project outside the source tree that loads a URDF arm through the installed urdf component: the component finds
# urdfdom (and through it its XML parser and console_bridge) by itself, and nodtamp_DATA_DIR names the installed data.
cmake_minimum_required(VERSION 3.20)
project(nodtamp_consumer_urdf LANGUAGES CXX)
find_package(nodtamp CONFIG REQUIRED COMPONENTS urdf)
add_executable(consumer_urdf main.cpp)
target_link_libraries(consumer_urdf PRIVATE nodtamp::urdf)
target_compile_definitions(consumer_urdf PRIVATE NODTAMP_DATA_DIR="${nodtamp_DATA_DIR}")
