# Must fail to configure: the package has no component "gazebo" (consumer_test.sh checks the message).
cmake_minimum_required(VERSION 3.20)
project(nodtamp_consumer_bad_component LANGUAGES CXX)
find_package(nodtamp CONFIG REQUIRED COMPONENTS gazebo)
