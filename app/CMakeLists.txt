# The programs. handey-cli is a launcher (cli/main.cpp) that answers help from the command
# table (cli/command_specs.cpp) and runs a command through one of two shared libraries beside
# it: libhandey_cli_light.so for the commands that need no OpenCV, OMPL or Embree, and
# libhandey_cli_full.so for every command; each links the command code (handey_cli) and only
# what its commands use, so a light command starts without loading the heavy libraries.
# handey and handey-robotd are wiring.
find_package(nlohmann_json 3 REQUIRED)

add_library(handey_cli_specs STATIC cli/command_specs.cpp)
target_include_directories(handey_cli_specs PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(handey_cli_specs PRIVATE handey::warnings)
set_target_properties(handey_cli_specs PROPERTIES POSITION_INDEPENDENT_CODE ON)

file(GLOB HANDEY_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cpp)
list(REMOVE_ITEM HANDEY_CLI_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/cli/main.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/cli/command_specs.cpp ${CMAKE_CURRENT_SOURCE_DIR}/cli/entry_light.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/cli/entry_full.cpp)
add_library(handey_cli STATIC ${HANDEY_CLI_SOURCES})
add_library(handey::cli ALIAS handey_cli)
target_include_directories(handey_cli PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(handey_cli PUBLIC handey::core handey::bench handey_cli_specs
                      PRIVATE handey::warnings nlohmann_json::nlohmann_json)
set_target_properties(handey_cli PROPERTIES POSITION_INDEPENDENT_CODE ON)
handey_layer(cli app/cli "exec;bench")

foreach(kind light full)
  add_library(handey_cli_${kind} SHARED cli/entry_${kind}.cpp)
  target_link_libraries(handey_cli_${kind} PRIVATE handey_cli handey::warnings
                        nlohmann_json::nlohmann_json)
  # Only the entry point is exported: the static code inside stays the library's own.
  set_target_properties(handey_cli_${kind} PROPERTIES CXX_VISIBILITY_PRESET hidden
                        VISIBILITY_INLINES_HIDDEN ON)
  target_link_options(handey_cli_${kind} PRIVATE -Wl,--as-needed -Wl,--exclude-libs,ALL)
endforeach()

add_executable(handey-cli cli/main.cpp)
target_link_libraries(handey-cli PRIVATE handey_cli_specs handey::warnings ${CMAKE_DL_LIBS})
add_dependencies(handey-cli handey_cli_light handey_cli_full)

if(HANDEY_BUILD_UI)
  add_executable(handey gui/main.cpp)
  target_link_libraries(handey PRIVATE handey::ui handey::warnings)
endif()

# The robot-controller simulator the workstation's robot link talks to.
add_executable(handey-robotd robotd/main.cpp)
target_link_libraries(handey-robotd PRIVATE handey::core handey::warnings)

handey_check_layers()
