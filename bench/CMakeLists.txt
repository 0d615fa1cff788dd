# Microbenchmarks (Google Benchmark). Optional: skipped with a message when it is not installed.
find_package(benchmark QUIET)
if(NOT benchmark_FOUND)
  message(STATUS "spb: Google Benchmark not found (Debian: libbenchmark-dev); benchmarks skipped")
  return()
endif()
