# handey_core: everything that plans, perceives and decides. No Qt, no VTK.
# Third-party libraries are PRIVATE: public headers expose only Eigen and the standard library.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(assimp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(fcl REQUIRED)
find_package(ccd REQUIRED)  # called directly for the hull pre-test (collision_world.cpp)
find_package(urdfdom REQUIRED)
find_package(Qhull REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d rgbd surface_matching flann)
find_package(embree 3 REQUIRED)
find_package(liblzf REQUIRED)
find_package(ompl REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(NETTLE REQUIRED IMPORTED_TARGET nettle)  # SHA-256 (core/common/digest.cpp)

file(GLOB HANDEY_CORE_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/*/*.cpp)

add_library(handey_core STATIC ${HANDEY_CORE_SOURCES})
add_library(handey::core ALIAS handey_core)
target_include_directories(handey_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(handey_core
  PUBLIC Eigen3::Eigen
  PRIVATE handey::warnings assimp::assimp nlohmann_json::nlohmann_json fcl ccd
          urdfdom::urdfdom_model Qhull::qhullcpp Qhull::qhull_r
          opencv_core opencv_imgproc opencv_imgcodecs opencv_calib3d opencv_rgbd
          opencv_surface_matching opencv_flann embree liblzf::liblzf
          ${OMPL_LIBRARIES} yaml-cpp PkgConfig::NETTLE)
target_include_directories(handey_core SYSTEM PRIVATE ${OMPL_INCLUDE_DIRS})
set_target_properties(handey_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
