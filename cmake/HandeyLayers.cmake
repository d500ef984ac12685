# The layers as a build fact. handey_layer(NAME DIR DEPS) declares that the files of DIR (a
# module) may include headers of the modules DEPS and of the modules those link, transitively,
# besides their own; a module's *_internal.hpp only from inside it (and its tests). At every
# build, cmake/check_layers.cmake reads the includes of each declared module and fails the
# build on a back-arrow, naming the file and the header.
set_property(GLOBAL PROPERTY HANDEY_LAYERS "")

function(handey_layer name dir deps)
  set_property(GLOBAL PROPERTY HANDEY_LAYER_DIR_${name} "${dir}")
  set(closure ${name})
  foreach(d ${deps})
    get_property(below GLOBAL PROPERTY HANDEY_LAYER_ALLOWED_${d})
    if(NOT below)
      message(FATAL_ERROR "handey_layer(${name}): module ${d} is not declared before it")
    endif()
    list(APPEND closure ${below})
  endforeach()
  list(REMOVE_DUPLICATES closure)
  set_property(GLOBAL PROPERTY HANDEY_LAYER_ALLOWED_${name} "${closure}")
  set_property(GLOBAL APPEND PROPERTY HANDEY_LAYERS ${name})
endfunction()

# Call once, after every module is declared: adds the check as a target every module library
# (and TARGETS) depends on, so a back-arrow fails the build before anything compiles.
function(handey_check_layers)
  cmake_parse_arguments(C "" "" "TARGETS" ${ARGN})
  get_property(layers GLOBAL PROPERTY HANDEY_LAYERS)
  set(spec "")
  set(inputs "")
  foreach(name ${layers})
    get_property(dir GLOBAL PROPERTY HANDEY_LAYER_DIR_${name})
    get_property(allowed GLOBAL PROPERTY HANDEY_LAYER_ALLOWED_${name})
    string(REPLACE ";" "," allowed_text "${allowed}")
    string(APPEND spec "${name}=${dir}=${allowed_text};")
    file(GLOB files CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/${dir}/*.cpp
         ${PROJECT_SOURCE_DIR}/${dir}/*.hpp)
    list(APPEND inputs ${files})
  endforeach()
  set(stamp ${CMAKE_BINARY_DIR}/handey_layers.stamp)
  add_custom_command(OUTPUT ${stamp}
    COMMAND ${CMAKE_COMMAND} "-DSPEC=${spec}" -DROOT=${PROJECT_SOURCE_DIR} -DSTAMP=${stamp}
            -P ${PROJECT_SOURCE_DIR}/cmake/check_layers.cmake
    DEPENDS ${inputs} ${PROJECT_SOURCE_DIR}/cmake/check_layers.cmake
    COMMENT "Checking the layers (cmake/check_layers.cmake)" VERBATIM)
  add_custom_target(handey_layers ALL DEPENDS ${stamp})
  foreach(name ${layers})
    if(TARGET handey_${name})
      add_dependencies(handey_${name} handey_layers)
    endif()
  endforeach()
  foreach(t ${C_TARGETS})
    add_dependencies(${t} handey_layers)
  endforeach()
endfunction()
