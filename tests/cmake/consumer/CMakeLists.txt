# A C++ user's project: find the installed ctrforce and solve one shape.
cmake_minimum_required(VERSION 3.18)
project(ctrforce_consumer LANGUAGES CXX)
find_package(ctrforce REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE ctrforce::core)
