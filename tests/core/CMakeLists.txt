# Extra (non-gtest) core tests. Each section belongs to the engineer named in it.

# --- gates/bounds: the committed scipy fixtures still equal what scipy computes now.
add_test(NAME core_bounds_fixtures_vs_live_scipy
         COMMAND ${FV_PYTHON} ${PROJECT_SOURCE_DIR}/tests/reference/make_bound_fixtures.py
                 --check ${PROJECT_SOURCE_DIR}/tests/reference/fixtures/bounds/bounds.json)
