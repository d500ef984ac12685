find_package(GTest REQUIRED)
include(HandeyTesting)

# Paths every test may use: the bundled models, the external data (tests skip without it),
# and the command-line program for end-to-end checks of exit codes and JSON.
add_library(handey_test_support STATIC support/test_support.cpp)
target_include_directories(handey_test_support PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(handey_test_support PUBLIC handey::core handey::bench GTest::gtest)
target_compile_definitions(handey_test_support PUBLIC
  HANDEY_SHARED_DATA_DIR="${HANDEY_SHARED_DATA_DIR}"
  HANDEY_MODELS_DIR="${HANDEY_MODELS_DIR}"
  HANDEY_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  HANDEY_CLI_PATH="$<TARGET_FILE:handey-cli>"
  HANDEY_ROBOTD_PATH="$<TARGET_FILE:handey-robotd>")
add_dependencies(handey_test_support handey-cli handey-robotd)

# One gtest executable per core module folder: tests/core/<module>/*_test.cpp; the checks on
# the real external data (*_data_test.cpp) get their own executable, labelled data (one label:
# gtest_discover_tests cannot pass a list of labels).
file(GLOB core_modules LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/core/*)
foreach(dir ${core_modules})
  if(IS_DIRECTORY ${dir})
    get_filename_component(module ${dir} NAME)
    file(GLOB sources CONFIGURE_DEPENDS ${dir}/*_test.cpp)
    file(GLOB data_sources CONFIGURE_DEPENDS ${dir}/*_data_test.cpp)
    if(data_sources)
      list(REMOVE_ITEM sources ${data_sources})
      handey_add_test(NAME handey_test_${module}_data GTEST SOURCES ${data_sources}
                      LIBS handey::core LABELS "data")
    endif()
    if(sources)
      handey_add_test(NAME handey_test_${module} GTEST SOURCES ${sources}
                      LIBS handey::core LABELS "core")
    endif()
  endif()
endforeach()

if(HANDEY_BUILD_UI AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/ui/CMakeLists.txt)
  add_subdirectory(ui)
endif()

# The localizer's test runs it on one thread of the task pool too (tbb::global_control).
if(TARGET handey_test_perception)
  find_package(TBB REQUIRED)
  target_link_libraries(handey_test_perception PRIVATE TBB::tbb)
endif()

# The placements data test checks them against a convex hull of its own (qhull called directly).
if(TARGET handey_test_planning_data)
  find_package(Qhull REQUIRED)
  target_link_libraries(handey_test_planning_data PRIVATE Qhull::qhullcpp Qhull::qhull_r)
endif()

# The layers are a build fact: the check names a back-arrow and a private header used from
# another module (a small tree of two modules, tests/data/layers).
add_test(NAME handey_layers_check_catches_a_back_arrow
         COMMAND ${CMAKE_COMMAND} "-DSPEC=low=low=low;high=high=high,low;"
                 -DROOT=${CMAKE_CURRENT_SOURCE_DIR}/data/layers
                 -DSTAMP=${CMAKE_CURRENT_BINARY_DIR}/layers_test.stamp
                 -P ${PROJECT_SOURCE_DIR}/cmake/check_layers.cmake)
set_tests_properties(handey_layers_check_catches_a_back_arrow PROPERTIES LABELS "core"
  PASS_REGULAR_EXPRESSION
  "low/a.hpp: includes high/b.hpp, but module low does not link high.*high/c.cpp: includes low/x_internal.hpp, private to module low")
# The light commands' library starts without the heavy ones.
add_test(NAME handey_cli_light_library_needs_no_opencv_ompl_embree
         COMMAND ${CMAKE_COMMAND} -DLIBRARY=$<TARGET_FILE:handey_cli_light>
                 "-DFORBIDDEN=opencv|ompl|embree|tbb|boost"
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/check_needed.cmake)
set_tests_properties(handey_cli_light_library_needs_no_opencv_ompl_embree PROPERTIES LABELS "core")
