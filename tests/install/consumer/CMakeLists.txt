# A tiny user project: finds the installed spb and links its namespaced targets.
cmake_minimum_required(VERSION 3.25)
project(spb_consumer LANGUAGES CXX)
find_package(spb 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE spb::core spb::hal)
