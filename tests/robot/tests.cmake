# The URDF loader needs urdfdom (Debian liburdfdom-dev, installed by scripts/setup).
find_package(urdfdom REQUIRED)
target_link_libraries(robot_urdf_arm_test PRIVATE urdfdom::urdfdom_model)
