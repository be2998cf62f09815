# Builds the example against an installed handcap:
#   cmake -S examples/track_sequence -B build-example -DCMAKE_PREFIX_PATH=/opt/handcap
#   cmake --build build-example
cmake_minimum_required(VERSION 3.16)
project(track_sequence LANGUAGES CXX)
find_package(handcap 0.1 REQUIRED)
add_executable(track_sequence track_sequence.cpp)
target_compile_features(track_sequence PRIVATE cxx_std_17)
target_link_libraries(track_sequence PRIVATE handcap::handcap)
