# libFuzzer targets: one per reader of outside input, handey_fuzz_<name> from
# fuzz_<name>.cpp. Only with -DHANDEY_FUZZ=ON and clang; scripts/fuzz.sh configures, builds,
# seeds (scripts/fuzz-corpus.sh) and runs them. README "Fuzzing" says how.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang" OR NOT CMAKE_C_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR
    "HANDEY_FUZZ=ON needs clang (libFuzzer and its sanitizers), but the compilers are "
    "${CMAKE_C_COMPILER_ID} (${CMAKE_C_COMPILER}) and ${CMAKE_CXX_COMPILER_ID} "
    "(${CMAKE_CXX_COMPILER}). Configure a fresh build folder with "
    "-DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14 (Debian package clang-14), "
    "or run scripts/fuzz.sh.")
endif()

# Every finding stops the run: undefined behaviour aborts instead of printing and going on.
# Assertions stay on (Eigen's index checks, nlohmann's) whatever the build type.
set(HANDEY_FUZZ_SANITIZERS -fsanitize=address,undefined -fno-sanitize-recover=all)
set(HANDEY_FUZZ_FLAGS ${HANDEY_FUZZ_SANITIZERS} -fno-omit-frame-pointer -g -UNDEBUG)

# The core's module libraries get the coverage instrumentation libFuzzer steers by, and the
# sanitizers; whatever links them (handey-cli, the seed maker) gets the sanitizer runtimes.
foreach(module common geometry world robot collision relations perception cell planning task exec)
  target_compile_options(handey_${module} PRIVATE -fsanitize=fuzzer-no-link ${HANDEY_FUZZ_FLAGS})
  target_link_options(handey_${module} INTERFACE ${HANDEY_FUZZ_SANITIZERS})
endforeach()
# The launcher loads the instrumented command libraries: the runtimes must come with it.
target_link_options(handey-cli PRIVATE ${HANDEY_FUZZ_SANITIZERS})

set(HANDEY_FUZZ_TARGETS
  scene task plan mesh_stl mesh_obj mesh_ply urdf srdf pcd depth_png depth_camera
  link_request link_reply xml_depth)
foreach(name ${HANDEY_FUZZ_TARGETS})
  add_executable(handey_fuzz_${name} fuzz_${name}.cpp)
  target_link_libraries(handey_fuzz_${name} PRIVATE handey::core handey::warnings)
  target_include_directories(handey_fuzz_${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(handey_fuzz_${name} PRIVATE HANDEY_MODELS_DIR="${HANDEY_MODELS_DIR}")
  target_compile_options(handey_fuzz_${name} PRIVATE -fsanitize=fuzzer ${HANDEY_FUZZ_FLAGS})
  target_link_options(handey_fuzz_${name} PRIVATE -fsanitize=fuzzer)
endforeach()

# Seeds that cannot be copied from models/: binary meshes, depth maps, PCD clouds.
find_package(liblzf REQUIRED)
add_executable(handey_fuzz_make_seeds make_seeds.cpp)
target_link_libraries(handey_fuzz_make_seeds PRIVATE handey::core handey::warnings liblzf::liblzf)
target_include_directories(handey_fuzz_make_seeds PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_options(handey_fuzz_make_seeds PRIVATE ${HANDEY_FUZZ_FLAGS})

list(TRANSFORM HANDEY_FUZZ_TARGETS PREPEND handey_fuzz_ OUTPUT_VARIABLE fuzz_executables)
add_custom_target(handey_fuzz DEPENDS ${fuzz_executables} handey_fuzz_make_seeds handey-cli)
