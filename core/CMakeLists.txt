# The planning core, one static library per module (core/<module>/), each linking only the
# modules below it: common < geometry < world < robot < collision < relations, perception <
# cell (the workcell model), planning < task < exec. No Qt, no VTK. Third-party libraries are PRIVATE except where a
# public header needs them (Eigen everywhere, nettle in common/digest.hpp).
# cmake/HandeyLayers.cmake checks, at every build, that no file includes a header of a module
# its own does not link, and that a module's *_internal.hpp stays inside it.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(assimp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(fcl REQUIRED)
find_package(ccd REQUIRED)  # called directly for the hull pre-test (collision/convex_pretest.cpp)
find_package(urdfdom REQUIRED)
find_package(Qhull REQUIRED)
find_package(Boost 1.74 REQUIRED)  # Boost.Geometry, header-only (geometry/polygon.cpp,
                                   # relations/face_overlap.cpp)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc)
find_package(PNG REQUIRED)  # depth maps (perception/depth_io.cpp)
find_package(embree 3 REQUIRED)
find_package(TBB REQUIRED)  # the localizer's independent hypotheses on the task pool Embree uses
find_package(liblzf REQUIRED)
find_package(ompl REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(NETTLE REQUIRED IMPORTED_TARGET nettle)  # SHA-256 (common/digest.cpp)
pkg_check_modules(TINYXML REQUIRED IMPORTED_TARGET tinyxml)  # the URDF's XML (robot/arm_model.cpp)
pkg_check_modules(CONSOLE_BRIDGE REQUIRED IMPORTED_TARGET console_bridge)  # urdfdom's log

include(HandeyLayers)

# handey_module(NAME DEPS <modules below> PRIVATE <third-party>)
function(handey_module name)
  cmake_parse_arguments(M "" "" "DEPS;PRIVATE" ${ARGN})
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${name}/*.cpp)
  add_library(handey_${name} STATIC ${sources})
  add_library(handey::${name} ALIAS handey_${name})
  target_include_directories(handey_${name} PUBLIC ${PROJECT_SOURCE_DIR})
  set(deps)
  foreach(d ${M_DEPS})
    list(APPEND deps handey_${d})
  endforeach()
  target_link_libraries(handey_${name} PUBLIC Eigen3::Eigen ${deps}
                        PRIVATE handey::warnings ${M_PRIVATE})
  set_target_properties(handey_${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  handey_layer(${name} "core/${name}" "${M_DEPS}")
endfunction()

handey_module(common PRIVATE nlohmann_json::nlohmann_json)
target_link_libraries(handey_common PUBLIC PkgConfig::NETTLE)
handey_module(geometry DEPS common
              PRIVATE nlohmann_json::nlohmann_json assimp::assimp Qhull::qhullcpp Qhull::qhull_r
                      Boost::headers)
handey_module(world DEPS geometry PRIVATE nlohmann_json::nlohmann_json)
handey_module(robot DEPS world
              PRIVATE nlohmann_json::nlohmann_json urdfdom::urdfdom_model PkgConfig::TINYXML
                      PkgConfig::CONSOLE_BRIDGE)
handey_module(collision DEPS robot PRIVATE fcl ccd)
handey_module(relations DEPS collision PRIVATE nlohmann_json::nlohmann_json Boost::headers)
handey_module(perception DEPS collision
              PRIVATE nlohmann_json::nlohmann_json opencv_core opencv_imgproc PNG::PNG embree
                      liblzf::liblzf TBB::tbb)
handey_module(planning DEPS perception relations
              PRIVATE nlohmann_json::nlohmann_json opencv_core opencv_imgproc ${OMPL_LIBRARIES})
target_include_directories(handey_planning SYSTEM PRIVATE ${OMPL_INCLUDE_DIRS})
handey_module(cell DEPS perception)
handey_module(task DEPS planning cell PRIVATE nlohmann_json::nlohmann_json)
handey_module(exec DEPS task PRIVATE nlohmann_json::nlohmann_json)

# Everything the product's core does, for the window, the programs and the tests.
add_library(handey_core INTERFACE)
add_library(handey::core ALIAS handey_core)
target_link_libraries(handey_core INTERFACE handey_exec)
