# The user's-arm planning test loads its arm through the urdf component.
target_link_libraries(motion_user_arm_planning_test PRIVATE nodtamp::urdf)
