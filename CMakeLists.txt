cmake_minimum_required(VERSION 3.22)
project(handey VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(HANDEY_BUILD_UI "Build the Qt/VTK workstation (handey_ui, handey)" ON)
option(HANDEY_BUILD_TESTS "Build the test suite" ON)
option(HANDEY_BUILD_BENCHMARKS "Build the Google Benchmark programs (never run by CI)" ON)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(HandeyWarnings)

# Where the external data lives for tests and benchmarks (they skip when it is absent).
set(HANDEY_SHARED_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../shared/data" CACHE PATH
    "Folder of the external test data (../shared/data)")
set(HANDEY_MODELS_DIR "${CMAKE_CURRENT_SOURCE_DIR}/models")

add_subdirectory(core)
if(HANDEY_BUILD_UI)
  add_subdirectory(ui)
endif()
add_subdirectory(app)

if(HANDEY_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(HANDEY_BUILD_BENCHMARKS)
  add_subdirectory(tests/benchmarks)
endif()
