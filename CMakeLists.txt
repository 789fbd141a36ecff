cmake_minimum_required(VERSION 3.25)
project(forceverify VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 23)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()
set(CMAKE_CXX_FLAGS_RELWITHDEBINFO "-O2 -g1")

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

option(FV_WERROR "Treat warnings as errors" OFF)
add_compile_options(-Wall -Wextra -Wpedantic)
if(FV_WERROR)
  add_compile_options(-Werror)
endif()

find_package(Threads REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(GTest REQUIRED)
find_package(benchmark REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(TOMLPP REQUIRED IMPORTED_TARGET tomlplusplus)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(Python3 COMPONENTS Interpreter)

# The library is layered along the data path; each layer is a static library that may
# only depend on the layers before it, so the link graph enforces the architecture:
#   core (trace, io, signal, neighbours, decision) -> verifier (verifier, sim, gates,
#   experiments) -> store -> service; rtde depends on core only.
# forceverify::forceverify is the one target applications link.
function(fv_layer name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  file(GLOB_RECURSE srcs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/${name}/*.cc)
  if(NOT srcs)  # a layer not written yet
    add_library(fv_${name} INTERFACE)
    target_include_directories(fv_${name} INTERFACE ${PROJECT_SOURCE_DIR}/include)
    target_link_libraries(fv_${name} INTERFACE ${ARG_DEPS})
    return()
  endif()
  add_library(fv_${name} STATIC ${srcs})
  target_include_directories(fv_${name} PUBLIC ${PROJECT_SOURCE_DIR}/include
                                         PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(fv_${name} PUBLIC ${ARG_DEPS})
endfunction()

fv_layer(core DEPS fmt::fmt Eigen3::Eigen nlohmann_json::nlohmann_json)
fv_layer(verifier DEPS fv_core)
fv_layer(store DEPS fv_verifier SQLite::SQLite3)
fv_layer(rtde DEPS fv_core Threads::Threads)
fv_layer(service DEPS fv_store fv_rtde PkgConfig::HTTPLIB PkgConfig::TOMLPP Threads::Threads)

add_library(forceverify_all INTERFACE)
target_link_libraries(forceverify_all INTERFACE fv_core fv_verifier fv_store fv_rtde fv_service)
add_library(forceverify::forceverify ALIAS forceverify_all)

file(GLOB app_srcs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/apps/forceverify/*.cc)
add_executable(forceverify ${app_srcs})
target_link_libraries(forceverify PRIVATE forceverify::forceverify CLI11::CLI11)
target_compile_definitions(forceverify PRIVATE FV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

enable_testing()
add_subdirectory(tests)
add_subdirectory(bench)
