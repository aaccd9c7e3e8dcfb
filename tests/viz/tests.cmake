# The interactive plan page must render in a real browser: write a sample page, screenshot it with headless
# Chromium (Debian's chromium package, installed by scripts/setup), and check the screenshot is not blank.
# Registered only where chromium and python3 are found; label "chromium" so that `ctest -LE chromium` skips it.
add_executable(viz_write_sample_page ${CMAKE_CURRENT_LIST_DIR}/write_sample_page.cpp)
target_link_libraries(viz_write_sample_page PRIVATE nodtamp::nodtamp nodtamp_project_flags)
find_program(NODTAMP_CHROMIUM NAMES chromium chromium-browser)
find_program(NODTAMP_PYTHON3 NAMES python3)
if(NODTAMP_CHROMIUM AND NODTAMP_PYTHON3)
  add_test(NAME viz.html_renders_in_chromium
           COMMAND ${NODTAMP_PYTHON3} ${CMAKE_CURRENT_LIST_DIR}/render_check.py ${NODTAMP_CHROMIUM}
                   $<TARGET_FILE:viz_write_sample_page> ${CMAKE_CURRENT_BINARY_DIR}/viz_render_check)
  set_tests_properties(viz.html_renders_in_chromium PROPERTIES LABELS "viz;chromium" TIMEOUT 240)
else()
  message(STATUS "nodtamp: chromium or python3 not found; the viz.html_renders_in_chromium test is not registered")
endif()
