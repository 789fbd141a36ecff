# One GoogleTest binary per layer (tests/<layer>/*_test.cc), so each layer's tests build
# and run against only the layers it depends on.
include(GoogleTest)
set(FV_SHARED_DIR "${PROJECT_SOURCE_DIR}/../shared" CACHE PATH "The shared/ folder (real traces)")
set(FV_PYTHON /usr/bin/python3 CACHE FILEPATH "Python with numpy, scipy and scikit-learn")

function(fv_tests layer)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${layer}/*_test.cc)
  if(NOT srcs)
    return()
  endif()
  add_executable(fv_${layer}_tests ${srcs})
  target_link_libraries(fv_${layer}_tests PRIVATE ${ARG_DEPS} GTest::gtest GTest::gmock GTest::gtest_main)
  target_include_directories(fv_${layer}_tests PRIVATE ${PROJECT_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(fv_${layer}_tests PRIVATE
    FV_SOURCE_DIR="${PROJECT_SOURCE_DIR}" FV_SHARED_DIR="${FV_SHARED_DIR}"
    FV_PYTHON="${FV_PYTHON}" FV_BINARY="$<TARGET_FILE:forceverify>")
  add_dependencies(fv_${layer}_tests forceverify)
  gtest_discover_tests(fv_${layer}_tests DISCOVERY_TIMEOUT 60
                       PROPERTIES ENVIRONMENT "FV_SHARED_DIR=${FV_SHARED_DIR}")
endfunction()

fv_tests(core DEPS fv_core)
fv_tests(verifier DEPS fv_verifier)
fv_tests(store DEPS fv_store)
fv_tests(rtde DEPS fv_rtde)
fv_tests(service DEPS fv_service)

# Further test scripts (live scipy/sklearn cross-checks, browser tests) register
# themselves in tests/<layer>/CMakeLists.txt when present.
foreach(layer core verifier store rtde service)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${layer}/CMakeLists.txt)
    add_subdirectory(${layer})
  endif()
endforeach()
