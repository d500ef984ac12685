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
option(HANDEY_FUZZ "Build the libFuzzer targets (clang only; core gets ASan, UBSan and coverage)" OFF)

# Rebuilds after a header change, and other build folders of the same checkout, reuse objects.
find_program(HANDEY_CCACHE ccache)
if(HANDEY_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_C_COMPILER_LAUNCHER ${HANDEY_CCACHE})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${HANDEY_CCACHE})
endif()

option(HANDEY_SANITIZE "Build everything with AddressSanitizer and UndefinedBehaviorSanitizer (scripts/test-sanitize.sh)" OFF)
if(HANDEY_SANITIZE)
  # Every target of the project (libraries, programs, tests): an error stops the program.
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(HandeyWarnings)

# Where the external data lives for tests and benchmarks (they skip when it is absent).
set(HANDEY_SHARED_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../shared/data" CACHE PATH
    "Folder of the external test data (../shared/data)")
set(HANDEY_MODELS_DIR "${CMAKE_CURRENT_SOURCE_DIR}/models")

add_subdirectory(core)
add_subdirectory(bench)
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
if(HANDEY_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
