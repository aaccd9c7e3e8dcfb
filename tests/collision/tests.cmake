# The scene and primitive tests compare against FCL (the FclChecker component and FCL's box-box test).
target_link_libraries(collision_scene_test PRIVATE nodtamp::fcl)
target_link_libraries(collision_primitives_test PRIVATE nodtamp::fcl)
