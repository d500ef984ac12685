# One place for the warning flags of every Handey target.
add_library(handey_warnings INTERFACE)
add_library(handey::warnings ALIAS handey_warnings)
target_compile_options(handey_warnings INTERFACE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic -Wno-unused-parameter>)
