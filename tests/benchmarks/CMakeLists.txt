# Google Benchmark programs: built with the project, never run by CI (speed is reported in
# the issue notes, not asserted). Run e.g. ./build/tests/benchmarks/handey_geometry_bench.
find_package(benchmark REQUIRED)
file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
foreach(src ${bench_sources})
  get_filename_component(name ${src} NAME_WE)
  add_executable(handey_${name} ${src})
  target_link_libraries(handey_${name} PRIVATE handey::core handey::bench benchmark::benchmark handey::warnings)
  target_compile_definitions(handey_${name} PRIVATE
    HANDEY_SHARED_DATA_DIR="${HANDEY_SHARED_DATA_DIR}" HANDEY_MODELS_DIR="${HANDEY_MODELS_DIR}")
endforeach()
