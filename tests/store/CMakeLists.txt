# The crash test's writer process (SIGKILLed at random points by crash_test.cc).
add_executable(store_crash_writer store_crash_writer.cc)
target_link_libraries(store_crash_writer PRIVATE fv_store)
if(TARGET fv_store_tests)
  add_dependencies(fv_store_tests store_crash_writer)
  target_compile_definitions(fv_store_tests PRIVATE
    FV_STORE_CRASH_WRITER="$<TARGET_FILE:store_crash_writer>")
endif()
