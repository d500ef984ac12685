add_executable(handey-cli cli/main.cpp)
target_link_libraries(handey-cli PRIVATE handey::core handey::warnings)

if(HANDEY_BUILD_UI)
  add_executable(handey gui/main.cpp)
  target_link_libraries(handey PRIVATE handey::ui handey::warnings)
endif()

# The robot-controller simulator the workstation's robot link talks to (issue 11).
add_executable(handey-robotd robotd/main.cpp)
target_link_libraries(handey-robotd PRIVATE handey::core handey::warnings)
