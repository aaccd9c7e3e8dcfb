# The scene and primitive tests compare against FCL (the FclChecker component and FCL's box-box test).
target_link_libraries(collision_scene_test PRIVATE nodtamp::fcl)
target_link_libraries(collision_primitives_test PRIVATE nodtamp::fcl)
# The certified motion test plans a user's URDF arm too (data/robots/six_axis_arm.*).
target_link_libraries(collision_certified_motion_test PRIVATE nodtamp::urdf)
