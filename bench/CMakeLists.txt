# handey_bench: the benchmark harnesses, outside the product libraries. The localization
# benchmark's generator and runner (locate_bench), the OpenCV PPF baseline it compares with,
# the gross-motion benchmark (motion_bench) and its MotionBenchMaker importer (mbm_import). The
# point-cloud segmentation and box fitting are the product's now (core/perception: the segment
# command, the world frame of a capture).
find_package(OpenCV 4 REQUIRED COMPONENTS core flann surface_matching)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
file(GLOB HANDEY_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(handey_bench STATIC ${HANDEY_BENCH_SOURCES})
add_library(handey::bench ALIAS handey_bench)
target_include_directories(handey_bench PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(handey_bench PUBLIC handey_planning
                      PRIVATE handey::warnings nlohmann_json::nlohmann_json opencv_core
                              opencv_flann opencv_surface_matching yaml-cpp)
set_target_properties(handey_bench PROPERTIES POSITION_INDEPENDENT_CODE ON)
handey_layer(bench bench "planning")
