# partface::viewer — the VTK layer. Depends on partface::core, never the reverse.
# VTK and CLI11 are found by the top-level CMakeLists (the tests need them too).
add_library(partface_viewer
  src/scene.cpp
  src/part_figure.cpp
  src/heatmap.cpp
  src/figure.cpp
  src/paper_figures.cpp
  src/charts.cpp
  src/report_drawing.cpp
  src/edit_session.cpp
  src/view_app.cpp
  src/annotate_app.cpp
  src/window.cpp
)
add_library(partface::viewer ALIAS partface_viewer)
target_include_directories(partface_viewer PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                                   $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
set_target_properties(partface_viewer PROPERTIES EXPORT_NAME viewer)
target_link_libraries(partface_viewer PUBLIC partface::core ${VTK_LIBRARIES})
target_compile_options(partface_viewer PRIVATE -Wall -Wextra)
vtk_module_autoinit(TARGETS partface_viewer MODULES ${VTK_LIBRARIES})

# Helpers both front ends use (mesh units, project files, size and range options).
add_library(partface_app_common STATIC apps/common.cpp)
target_include_directories(partface_app_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/apps)
target_link_libraries(partface_app_common PUBLIC partface::viewer CLI11::CLI11)
target_compile_definitions(partface_app_common PRIVATE PARTFACE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_compile_options(partface_app_common PRIVATE -Wall -Wextra)

add_executable(partface
  apps/partface_main.cpp
  apps/cmd_data.cpp
  apps/cmd_annotate.cpp
  apps/cmd_build.cpp
  apps/cmd_model.cpp
  apps/cmd_edit.cpp
  apps/cmd_register.cpp
  apps/cmd_experiment.cpp
  apps/cmd_figure.cpp
  apps/cmd_report.cpp
)
target_link_libraries(partface PRIVATE partface_app_common partface::viewer CLI11::CLI11)
target_compile_options(partface PRIVATE -Wall -Wextra)
target_compile_definitions(partface PRIVATE PARTFACE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
vtk_module_autoinit(TARGETS partface MODULES ${VTK_LIBRARIES})

# partface-view: the interactive window (shares the command's helpers for sizes, ranges and mesh units).
add_executable(partface-view apps/partface_view.cpp)
target_link_libraries(partface-view PRIVATE partface_app_common partface::viewer CLI11::CLI11)
target_compile_options(partface-view PRIVATE -Wall -Wextra)
vtk_module_autoinit(TARGETS partface-view MODULES ${VTK_LIBRARIES})

# Installed: partface::viewer (find_package(partface COMPONENTS viewer)), the two front ends, and the project's
# own data files they read (scans/), found beside the installed executables.
install(TARGETS partface_viewer EXPORT partfaceViewerTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT partfaceViewerTargets NAMESPACE partface:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/partface)
install(TARGETS partface partface-view RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/scans/ DESTINATION ${CMAKE_INSTALL_DATADIR}/partface/scans)
