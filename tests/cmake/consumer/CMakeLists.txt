# A C++ user's project: find the installed ctrforce and solve one shape, with the compiled core
# (ctrforce::ctrforce, the default) or the header-only one (-DCTRFORCE_TARGET=core).
cmake_minimum_required(VERSION 3.18)
project(ctrforce_consumer LANGUAGES CXX)
set(CTRFORCE_TARGET ctrforce CACHE STRING "ctrforce::ctrforce (compiled) or ctrforce::core (header-only)")
find_package(ctrforce REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE ctrforce::${CTRFORCE_TARGET})
