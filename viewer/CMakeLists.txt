# partface::viewer — the VTK layer. Depends on partface::core, never the reverse.
# VTK and CLI11 are found by the top-level CMakeLists (the tests need them too).
add_library(partface_viewer
  src/scene.cpp
  src/part_figure.cpp
  src/heatmap.cpp
  src/figure.cpp
  src/charts.cpp
)
add_library(partface::viewer ALIAS partface_viewer)
target_include_directories(partface_viewer PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(partface_viewer PUBLIC partface::core ${VTK_LIBRARIES})
target_compile_options(partface_viewer PRIVATE -Wall -Wextra)
vtk_module_autoinit(TARGETS partface_viewer MODULES ${VTK_LIBRARIES})

add_executable(partface
  apps/partface_main.cpp
  apps/cmd_data.cpp
  apps/cmd_annotate.cpp
  apps/cmd_model.cpp
  apps/cmd_edit.cpp
  apps/cmd_experiment.cpp
  apps/cmd_figure.cpp
  apps/cmd_report.cpp
)
target_link_libraries(partface PRIVATE partface::viewer CLI11::CLI11)
target_compile_options(partface PRIVATE -Wall -Wextra)
target_compile_definitions(partface PRIVATE PARTFACE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
vtk_module_autoinit(TARGETS partface MODULES ${VTK_LIBRARIES})
