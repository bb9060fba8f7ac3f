# Google Benchmark binaries: speed targets live here, not in the tests.
find_package(benchmark REQUIRED)
add_executable(bench_blend bench_blend.cpp)
target_link_libraries(bench_blend PRIVATE partface::core benchmark::benchmark)
target_compile_definitions(bench_blend PRIVATE PARTFACE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(bench_build bench_build.cpp)
target_link_libraries(bench_build PRIVATE partface::core benchmark::benchmark)
target_compile_definitions(bench_build PRIVATE PARTFACE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(bench_dense bench_dense.cpp)
target_link_libraries(bench_dense PRIVATE partface::core benchmark::benchmark)

add_executable(bench_registration bench_registration.cpp)
target_link_libraries(bench_registration PRIVATE partface::core benchmark::benchmark)

add_executable(bench_baselines bench_baselines.cpp)
target_link_libraries(bench_baselines PRIVATE partface::core benchmark::benchmark)

if(PARTFACE_BUILD_VIEWER)
  add_executable(bench_view bench_view.cpp)
  target_link_libraries(bench_view PRIVATE partface::viewer benchmark::benchmark)
  vtk_module_autoinit(TARGETS bench_view MODULES ${VTK_LIBRARIES})
endif()
