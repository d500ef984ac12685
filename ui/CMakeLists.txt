# handey_ui: Qt 5 Widgets + VTK 9.1. controllers/ (QObject logic, no widgets, testable
# without OpenGL), render/ (core Scene -> VTK actors, off-screen capable), widgets/ (thin).
find_package(Qt5 5.15 REQUIRED COMPONENTS Widgets)
# Debian's VTK 9.1 config refers to these targets; find them first.
find_package(MPI QUIET COMPONENTS C)
find_package(JsonCpp QUIET)
find_package(VTK 9.1 REQUIRED COMPONENTS
  CommonCore CommonDataModel FiltersSources FiltersCore InteractionStyle InteractionWidgets
  RenderingCore RenderingOpenGL2 RenderingAnnotation RenderingFreeType IOImage GUISupportQt)

set(CMAKE_AUTOMOC ON)
file(GLOB HANDEY_UI_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/controllers/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/render/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/widgets/*.cpp)
file(GLOB HANDEY_UI_HEADERS CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/controllers/*.hpp
  ${CMAKE_CURRENT_SOURCE_DIR}/render/*.hpp
  ${CMAKE_CURRENT_SOURCE_DIR}/widgets/*.hpp)

add_library(handey_ui STATIC ${HANDEY_UI_SOURCES} ${HANDEY_UI_HEADERS})
add_library(handey::ui ALIAS handey_ui)
target_include_directories(handey_ui PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(handey_ui PUBLIC handey::core Qt5::Widgets ${VTK_LIBRARIES}
                      PRIVATE handey::warnings)
vtk_module_autoinit(TARGETS handey_ui MODULES ${VTK_LIBRARIES})
# The bundled models of the source tree, found when the program runs from elsewhere.
target_compile_definitions(handey_ui PRIVATE HANDEY_MODELS_DIR="${HANDEY_MODELS_DIR}")
