# partface::core — the geometry, model and measurement library. Never depends on VTK.
add_library(partface_core
  src/core/memory.cpp
  src/core/progress.cpp
  src/core/atomic_file.cpp
  src/core/version.cpp
  src/core/kernels.cpp
  src/core/hash.cpp
  src/io/staged_outputs.cpp
  src/io/csv.cpp
  src/io/manifest.cpp
  src/io/units.cpp
  src/io/dataset.cpp
  src/io/hdf5.cpp

  src/io/vtp.cpp
  src/io/json_read.cpp
  src/mesh/mesh.cpp
  src/mesh/surface.cpp
  src/mesh/io.cpp
  src/mesh/patch_vertices.cpp
  src/mesh/topology.cpp
  src/mesh/geometry.cpp
  src/mesh/heat_geodesics.cpp
  src/data/ict.cpp
  src/data/screen.cpp
  src/data/raw_scan.cpp
  src/measure/landmarks.cpp
  src/measure/measurements.cpp
  src/annotate/ict_rules.cpp
  src/annotate/grow_mask.cpp
  src/annotate/from_files.cpp
  src/annotate/transfer.cpp
  src/annotate/annotation_session.cpp
  src/registration/carry_displacement.cpp
  src/registration/model_fit.cpp
  src/registration/nonrigid_icp.cpp
  src/registration/register_scan.cpp
  src/registration/register_scans.cpp
  src/parts/mask.cpp
  src/mesh/align.cpp
  src/mesh/aligned_distance.cpp
  src/pca/pca.cpp
  src/regression/regression.cpp
  src/mesh/laplacian.cpp
  src/blend/blender.cpp
  src/model/geometric_error.cpp
  src/model/part_model.cpp
  src/model/cohort.cpp
  src/select/eigen_selection.cpp
  src/select/measurement_selection.cpp
  src/mapping/anthropometry.cpp
  src/build/build.cpp
  src/build/model_file.cpp
  src/edit/closed_loop.cpp
  src/edit/face_editor.cpp
  src/baselines/splocs.cpp
  src/baselines/clustered_pca.cpp
  src/baselines/face_model.cpp
  src/experiments/context.cpp
  src/experiments/comparison.cpp
  src/experiments/tables.cpp
  src/experiments/selection_study.cpp
  src/experiments/differences.cpp
  src/experiments/face_figures.cpp
  src/experiments/registration_study.cpp
)
add_library(partface::core ALIAS partface_core)
target_compile_features(partface_core PUBLIC cxx_std_17)
find_package(Threads REQUIRED)
target_include_directories(partface_core PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                                 $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
set_target_properties(partface_core PROPERTIES EXPORT_NAME core)
target_link_libraries(partface_core
  PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE OpenMeshCore HDF5::HDF5 CGAL::CGAL)
target_compile_options(partface_core PRIVATE -Wall -Wextra)
set_source_files_properties(src/core/version.cpp PROPERTIES COMPILE_DEFINITIONS
                            PARTFACE_VERSION="${PROJECT_VERSION}")

# Sanitizers reach every consumer (viewer, apps, tests) through the core's usage requirements.
if(PARTFACE_FUZZ)
  # Coverage instrumentation for libFuzzer in the code under test (the fuzz targets add the driver); private,
  # so the unit tests built beside the fuzz targets (preset asan) do not instrument their own code.
  target_compile_options(partface_core PRIVATE -fsanitize=fuzzer-no-link)
endif()
if(PARTFACE_SANITIZE OR PARTFACE_FUZZ)
  target_compile_options(partface_core PUBLIC -fsanitize=address,undefined -fno-omit-frame-pointer
                                              -fno-sanitize-recover=undefined)
  target_link_options(partface_core PUBLIC -fsanitize=address,undefined)
endif()

# Installed as partface::core (find_package(partface), see cmake/partfaceConfig.cmake.in).
install(TARGETS partface_core EXPORT partfaceCoreTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT partfaceCoreTargets NAMESPACE partface:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/partface)
