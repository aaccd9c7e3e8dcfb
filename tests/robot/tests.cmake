# The URDF loader is the urdf component (urdfdom; Debian liburdfdom-dev, installed by scripts/setup); the NLopt IK
# the nlopt component.
target_link_libraries(robot_urdf_arm_test PRIVATE nodtamp::urdf)
target_link_libraries(robot_ik_test PRIVATE nodtamp::nlopt)
