cmake_minimum_required(VERSION 3.20)
# C is needed by Debian's VTK 9.1 config (it probes MPI C).
project(PartFace VERSION 0.1.0 LANGUAGES C CXX)
# compile_commands.json for clang-tidy (.clang-tidy) and editors.
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(PARTFACE_BUILD_VIEWER "Build the VTK viewer and the partface apps" ON)
option(PARTFACE_BUILD_TESTS "Build the GoogleTest suites" ON)
option(PARTFACE_BUILD_BENCH "Build the Google Benchmark binaries" ON)
option(PARTFACE_BUILD_PYTHON "Build the Python module (pybind11)" ON)
option(PARTFACE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(PARTFACE_FUZZ "Build the libFuzzer targets (clang; implies the sanitizers)" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenMesh REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
set(HDF5_PREFER_PARALLEL FALSE)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(CGAL REQUIRED)  # surface remeshing and closest points (mesh/surface.hpp)
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/lib/cmake)
find_package(CHOLMOD REQUIRED)  # METIS fill-reducing orderings (numerics/sparse_order.hpp)

include(GNUInstallDirs)
add_subdirectory(lib)
if(PARTFACE_BUILD_VIEWER)
  find_package(MPI COMPONENTS C)  # Debian's VTK 9.1 config needs MPI found first
  find_package(VTK 9.1 REQUIRED COMPONENTS
    CommonCore CommonDataModel FiltersCore FiltersSources IOImage IOXML
    RenderingCore RenderingOpenGL2 RenderingFreeType RenderingAnnotation InteractionStyle
    InteractionWidgets ChartsCore ViewsContext2D RenderingContext2D RenderingContextOpenGL2)
  find_package(CLI11 REQUIRED)
  add_subdirectory(viewer)
endif()
if(PARTFACE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(PARTFACE_BUILD_PYTHON AND PARTFACE_BUILD_VIEWER)  # its tests compare it with the partface command
  add_subdirectory(lib/python)
endif()
if(PARTFACE_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

# The package: find_package(partface [COMPONENTS viewer]) against an installed tree.
include(CMakePackageConfigHelpers)
configure_package_config_file(lib/cmake/partfaceConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/partfaceConfig.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/partface)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/partfaceConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/partfaceConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/partfaceConfigVersion.cmake
              lib/cmake/FindCHOLMOD.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/partface)
