# The conformance suites run on every shipped type: UrdfArm needs the urdf component, FclChecker the fcl component,
# and the example arm of examples/custom_robot.cpp lives in examples/custom_robot_arm.hpp.
target_link_libraries(testing_conformance_test PRIVATE nodtamp::urdf nodtamp::fcl)
target_include_directories(testing_conformance_test PRIVATE ${PROJECT_SOURCE_DIR}/examples)
