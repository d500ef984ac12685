# The programs. handey_cli is the command-line twin's code (app/cli/, a library so that the
# tests can drive its commands in process); handey-cli, handey and handey-robotd are wiring.
find_package(nlohmann_json 3 REQUIRED)
file(GLOB HANDEY_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cpp)
list(REMOVE_ITEM HANDEY_CLI_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/cli/main.cpp)
add_library(handey_cli STATIC ${HANDEY_CLI_SOURCES})
add_library(handey::cli ALIAS handey_cli)
target_include_directories(handey_cli PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(handey_cli PUBLIC handey::core handey::bench
                      PRIVATE handey::warnings nlohmann_json::nlohmann_json)
handey_layer(cli app/cli "exec;bench")

add_executable(handey-cli cli/main.cpp)
target_link_libraries(handey-cli PRIVATE handey::cli handey::warnings)

if(HANDEY_BUILD_UI)
  add_executable(handey gui/main.cpp)
  target_link_libraries(handey PRIVATE handey::ui handey::warnings)
endif()

# The robot-controller simulator the workstation's robot link talks to.
add_executable(handey-robotd robotd/main.cpp)
target_link_libraries(handey-robotd PRIVATE handey::core handey::warnings)

handey_check_layers()
