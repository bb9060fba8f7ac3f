# A project that uses an installed PartFace: find_package(partface), link partface::core, run it.
# .ci/consumer builds it against `cmake --install` of the main build.
cmake_minimum_required(VERSION 3.20)
project(partface_consumer LANGUAGES C CXX)
find_package(partface 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE partface::core)
