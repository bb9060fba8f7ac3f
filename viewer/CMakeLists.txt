# partface::viewer — the VTK layer. Depends on partface::core, never the reverse.
find_package(MPI COMPONENTS C)  # Debian's VTK 9.1 config needs it found first
find_package(VTK 9.1 REQUIRED COMPONENTS
  CommonCore CommonDataModel FiltersCore FiltersSources IOImage IOXML
  RenderingCore RenderingOpenGL2 RenderingFreeType RenderingAnnotation InteractionStyle)
find_package(CLI11 REQUIRED)

add_library(partface_viewer
  src/scene.cpp
  src/part_figure.cpp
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
)
target_link_libraries(partface PRIVATE partface::viewer CLI11::CLI11)
target_compile_options(partface PRIVATE -Wall -Wextra)
target_compile_definitions(partface PRIVATE PARTFACE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
vtk_module_autoinit(TARGETS partface MODULES ${VTK_LIBRARIES})
