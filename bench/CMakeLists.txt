# Google Benchmark binaries: bench/<name>_bench.cc -> fv_<name>_bench.
file(GLOB bench_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cc)
foreach(src ${bench_srcs})
  get_filename_component(name ${src} NAME_WE)
  add_executable(fv_${name} ${src})
  target_link_libraries(fv_${name} PRIVATE forceverify::forceverify benchmark::benchmark)
endforeach()
