# Extra (non-gtest) core tests. Each section belongs to the engineer named in it.

# --- gates/bounds: the committed scipy fixtures still equal what scipy computes now.
add_test(NAME core_bounds_fixtures_vs_live_scipy
         COMMAND ${FV_PYTHON} ${PROJECT_SOURCE_DIR}/tests/reference/make_bound_fixtures.py
                 --check ${PROJECT_SOURCE_DIR}/tests/reference/fixtures/bounds/bounds.json)

# --- core (signal, neighbours, votes): live scipy/sklearn cross-check. The fixture script
# regenerates every oracle file with the installed scipy/sklearn into the build dir, then
# the same C++ fixture tests that read the committed copy run against the fresh files.
set(FV_CORE_LIVE_FIXTURES ${CMAKE_CURRENT_BINARY_DIR}/core_fixtures_live)
add_test(NAME core_fixtures_regenerate_live
         COMMAND ${FV_PYTHON} ${PROJECT_SOURCE_DIR}/tests/reference/make_core_fixtures.py
                 --out ${FV_CORE_LIVE_FIXTURES})
set_tests_properties(core_fixtures_regenerate_live PROPERTIES FIXTURES_SETUP fv_core_live)
if(TARGET fv_core_tests)
  add_test(NAME core_signal_knn_vs_live_scipy_sklearn
           COMMAND fv_core_tests
                   --gtest_filter=SavgolFixture.*:DownsampleFixture.*:FeaturesFixture.*:KnnFixture.*)
  set_tests_properties(core_signal_knn_vs_live_scipy_sklearn PROPERTIES
                       FIXTURES_REQUIRED fv_core_live
                       ENVIRONMENT "FV_CORE_FIXTURES=${FV_CORE_LIVE_FIXTURES}")
endif()

# --- io (datasets): the committed .npy fixtures still equal what numpy writes now.
add_test(NAME core_io_npy_fixtures_vs_live_numpy
         COMMAND ${FV_PYTHON} ${PROJECT_SOURCE_DIR}/tests/reference/make_io_fixtures.py
                 --check ${PROJECT_SOURCE_DIR}/tests/reference/fixtures/io)
