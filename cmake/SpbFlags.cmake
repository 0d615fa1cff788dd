# Shipping flags for the library code (core, hal, port): no exceptions, no RTTI, no Eigen heap,
# strict warnings as errors. Tests and apps link against libraries built with these flags.
set(SPB_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wdouble-promotion -Wconversion
    -Wsign-conversion -Wnon-virtual-dtor -Wold-style-cast -Werror)

# spb_shipping_flags(target): the embedded-style rules of DESIGN.md for a library target.
function(spb_shipping_flags target)
  get_target_property(kind ${target} TYPE)
  if(kind STREQUAL "INTERFACE_LIBRARY")
    return()
  endif()
  target_compile_options(${target} PRIVATE ${SPB_WARNINGS} -fno-exceptions -fno-rtti)
  target_compile_definitions(${target} PRIVATE EIGEN_NO_MALLOC)
endfunction()

# spb_warnings(target): strict warnings for apps, tests and benchmarks (exceptions allowed).
function(spb_warnings target)
  target_compile_options(${target} PRIVATE ${SPB_WARNINGS})
endfunction()
