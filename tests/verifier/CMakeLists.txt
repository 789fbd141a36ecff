# Live cross-check: `forceverify experiment online --order given` on a small simulated cell
# equals the scikit-learn reference (tests/reference/online_sklearn.py) trial for trial,
# for l = 100 / 50 and both refit policies. Needs /usr/bin/python3 with scikit-learn.
add_test(NAME experiment_online_equals_sklearn_live
         COMMAND ${FV_PYTHON} ${PROJECT_SOURCE_DIR}/tests/reference/online_sklearn.py
                 --check-binary $<TARGET_FILE:forceverify>)
set_tests_properties(experiment_online_equals_sklearn_live PROPERTIES TIMEOUT 300)
