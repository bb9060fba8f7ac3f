# The library: one static library per area (lib/include/partface/<area>, lib/src/<area>), each linking only
# the areas it builds on, and partface::core, the umbrella a consumer links. Never depends on VTK.
#
# Each area compiles against an include tree of its own (in the build folder: partface/<area> linked to the
# area's headers), plus those of the areas it links. A header of an area it does not build on is not on its
# include path: an include that runs up the layers fails to compile (the test Layering.AnUpwardIncludeFails).
find_package(Threads REQUIRED)
set(partface_areas "")
function(partface_area area)
  cmake_parse_arguments(A "" "" "SOURCES;AREAS;LIBS" ${ARGN})
  add_library(partface_${area} STATIC ${A_SOURCES})
  # Position-independent: the Python module (lib/python) links the areas into a shared object. Without
  # semantic interposition (nothing interposes the library's own functions), so GCC inlines within a file
  # as it does without -fPIC (-fPIC alone made the ICT build 15% slower).
  set_target_properties(partface_${area} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    target_compile_options(partface_${area} PRIVATE -fno-semantic-interposition)
  endif()
  add_library(partface::${area} ALIAS partface_${area})
  set(tree ${CMAKE_CURRENT_BINARY_DIR}/areas/${area})
  file(MAKE_DIRECTORY ${tree}/partface)
  file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR}/include/partface/${area} ${tree}/partface/${area} SYMBOLIC)
  target_include_directories(partface_${area} PUBLIC $<BUILD_INTERFACE:${tree}>
                                                     $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_compile_features(partface_${area} PUBLIC cxx_std_17)
  target_compile_options(partface_${area} PRIVATE -Wall -Wextra)
  list(TRANSFORM A_AREAS PREPEND partface::)
  target_link_libraries(partface_${area} PUBLIC ${A_AREAS} ${A_LIBS})
  set_target_properties(partface_${area} PROPERTIES EXPORT_NAME ${area} OUTPUT_NAME partface_${area})
  # Sanitizers reach every consumer (viewer, apps, tests) through the usage requirements.
  if(PARTFACE_FUZZ)
    # Coverage instrumentation for libFuzzer in the code under test (the fuzz targets add the driver);
    # private, so the unit tests built beside the fuzz targets (preset asan) do not instrument their own code.
    target_compile_options(partface_${area} PRIVATE -fsanitize=fuzzer-no-link)
  endif()
  if(PARTFACE_SANITIZE OR PARTFACE_FUZZ)
    target_compile_options(partface_${area} PUBLIC -fsanitize=address,undefined -fno-omit-frame-pointer
                                                   -fno-sanitize-recover=undefined)
    target_link_options(partface_${area} PUBLIC -fsanitize=address,undefined)
  endif()
  set(partface_areas ${partface_areas} partface_${area} PARENT_SCOPE)
endfunction()

partface_area(base
  SOURCES
    src/base/memory.cpp
    src/base/progress.cpp
    src/base/atomic_file.cpp
    src/base/version.cpp
    src/base/kernels.cpp
    src/base/hash.cpp
  LIBS PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads)
partface_area(mesh
  SOURCES
    src/mesh/mesh.cpp
    src/mesh/surface.cpp
    src/mesh/io.cpp
    src/mesh/patch_vertices.cpp
    src/mesh/topology.cpp
    src/mesh/geometry.cpp
    src/mesh/heat_geodesics.cpp
    src/mesh/align.cpp
    src/mesh/aligned_distance.cpp
    src/mesh/laplacian.cpp
  AREAS base
  LIBS PRIVATE OpenMeshCore CGAL::CGAL)
partface_area(io
  SOURCES
    src/io/staged_outputs.cpp
    src/io/csv.cpp
    src/io/manifest.cpp
    src/io/units.cpp
    src/io/dataset.cpp
    src/io/hdf5.cpp
    src/io/vtp.cpp
    src/io/json_read.cpp
  AREAS mesh
  LIBS PRIVATE HDF5::HDF5)
partface_area(parts
  SOURCES
    src/parts/mask.cpp
  AREAS io)
partface_area(measure
  SOURCES
    src/measure/landmarks.cpp
    src/measure/measurements.cpp
  AREAS io)
partface_area(data
  SOURCES
    src/data/ict.cpp
    src/data/screen.cpp
    src/data/raw_scan.cpp
  AREAS io)
partface_area(pca
  SOURCES
    src/pca/pca.cpp
  AREAS mesh)
partface_area(regression
  SOURCES
    src/regression/regression.cpp
  AREAS base)
partface_area(numerics
  SOURCES
    src/numerics/kmeans.cpp
    src/numerics/smallest_eigenvectors.cpp
    src/numerics/sparse_order.cpp
  AREAS base
  LIBS PRIVATE CHOLMOD::CHOLMOD)
partface_area(model
  SOURCES
    src/model/geometric_error.cpp
    src/model/part_model.cpp
    src/model/cohort.cpp
    src/model/model_file.cpp
  AREAS parts pca measure regression)
partface_area(blend
  SOURCES
    src/blend/blender.cpp
    src/blend/fast_blender.cpp
    src/blend/ring_solver.cpp
  AREAS model)
partface_area(select
  SOURCES
    src/select/eigen_selection.cpp
    src/select/measurement_selection.cpp
  AREAS blend regression)
partface_area(mapping
  SOURCES
    src/mapping/anthropometry.cpp
  AREAS select measure)
partface_area(build
  SOURCES
    src/build/build.cpp
    src/build/model_tools.cpp
  AREAS mapping)
partface_area(registration
  SOURCES
    src/registration/carry_displacement.cpp
    src/registration/model_fit.cpp
    src/registration/nonrigid_icp.cpp
    src/registration/register_scan.cpp
    src/registration/register_scans.cpp
  AREAS build numerics)
partface_area(edit
  SOURCES
    src/edit/closed_loop.cpp
    src/edit/face_editor.cpp
  AREAS build)
partface_area(annotate
  SOURCES
    src/annotate/ict_rules.cpp
    src/annotate/grow_mask.cpp
    src/annotate/from_files.cpp
    src/annotate/transfer.cpp
    src/annotate/annotation_session.cpp
  AREAS registration)
partface_area(baselines
  SOURCES
    src/baselines/splocs.cpp
    src/baselines/clustered_pca.cpp
    src/baselines/face_model.cpp
  AREAS edit numerics)
partface_area(experiments
  SOURCES
    src/experiments/context.cpp
    src/experiments/comparison.cpp
    src/experiments/tables.cpp
    src/experiments/selection_study.cpp
    src/experiments/differences.cpp
    src/experiments/face_figures.cpp
    src/experiments/registration_study.cpp
  AREAS baselines registration data)
partface_area(report
  SOURCES
    src/report/page.cpp
    src/report/report.cpp
    src/report/sections.cpp
  AREAS experiments)
set_source_files_properties(src/base/version.cpp PROPERTIES COMPILE_DEFINITIONS
                            PARTFACE_VERSION="${PROJECT_VERSION}")

# partface::core: every area (what a consumer links).
add_library(partface_core INTERFACE)
add_library(partface::core ALIAS partface_core)
set_target_properties(partface_core PROPERTIES EXPORT_NAME core)
target_link_libraries(partface_core INTERFACE partface::report partface::annotate)

# Installed as partface::core and partface::<area> (find_package(partface), see cmake/partfaceConfig.cmake.in).
install(TARGETS partface_core ${partface_areas} EXPORT partfaceCoreTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT partfaceCoreTargets NAMESPACE partface:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/partface)
