# A downstream project: proves that find_package(ehvalve) works from an install prefix.
cmake_minimum_required(VERSION 3.20)
project(ehvalve_consumer LANGUAGES CXX)
find_package(ehvalve 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE ehvalve::ehvalve)
