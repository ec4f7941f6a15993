# `meldrt demo` under a private Xvfb display on whatever Vulkan driver is installed (lavapipe
# in CI): argument errors, screenshot vs. headless render on both backends, resizing, SIGINT.
add_executable(meldrt_compare_png compare_png.cpp)
target_link_libraries(meldrt_compare_png PRIVATE meldrt_cpu)

add_test(NAME "demo: window, screenshot, resize" COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/run_demo_tests.sh"
  "$<TARGET_FILE:meldrt>" "$<TARGET_FILE:meldrt_compare_png>" "${PROJECT_SOURCE_DIR}" "${CMAKE_CURRENT_BINARY_DIR}/demo-tmp")
set_tests_properties("demo: window, screenshot, resize" PROPERTIES TIMEOUT 600
  ENVIRONMENT "MELDRT_VALIDATION=1;${MELDRT_TEST_CACHE}")

# The camera controller on its own (no window).
add_executable(meldrt_demo_unit_tests test_camera_control.cpp "${PROJECT_SOURCE_DIR}/engine/demo/camera_control.cpp")
target_link_libraries(meldrt_demo_unit_tests PRIVATE meldrt_cpu Catch2::Catch2WithMain)
catch_discover_tests(meldrt_demo_unit_tests TEST_PREFIX "demo: " PROPERTIES TIMEOUT 60)
