# The dashboard in headless Chromium (playwright-core from web/node_modules, Debian chromium).
# Skipped (exit 77), not passed, when Chromium or the npm packages are not installed.
find_program(FV_NODE node PATHS /usr/bin)
if(FV_NODE)
  add_test(NAME service_dashboard_browser
           COMMAND ${FV_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/dashboard_browser_test.mjs
                   $<TARGET_FILE:forceverify> ${PROJECT_SOURCE_DIR}/web ${CMAKE_BINARY_DIR}/dashboard.png)
  set_tests_properties(service_dashboard_browser PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 180)
endif()

# The examples/ C++ client must keep compiling (built with the service tests; not run here).
add_executable(fv_example_client ${PROJECT_SOURCE_DIR}/examples/client.cc)
target_link_libraries(fv_example_client PRIVATE PkgConfig::HTTPLIB nlohmann_json::nlohmann_json Threads::Threads)
add_dependencies(fv_service_tests fv_example_client)
