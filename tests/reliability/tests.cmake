# The reliability tests assert on messages with gMock matchers (EXPECT_THAT(message, HasSubstr(...))).
foreach(reliability_test IN ITEMS reliability_limits_test reliability_bad_input_test)
  if(TARGET ${reliability_test})
    target_link_libraries(${reliability_test} PRIVATE GTest::gmock)
  endif()
endforeach()
# The bad-input matrix loads a URDF: the urdf component.
target_link_libraries(reliability_bad_input_test PRIVATE nodtamp::urdf)
