# One GoogleTest executable per area, registered with CTest. Run the suite under `xvfb-run -a` (the viewer
# and CLI tests render offscreen).
find_package(GTest REQUIRED)
include(GoogleTest)

add_library(partface_test_support STATIC support/test_support.cpp)
target_include_directories(partface_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(partface_test_support PUBLIC partface::core GTest::gtest)
target_compile_definitions(partface_test_support PUBLIC PARTFACE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                        PARTFACE_TEST_FIXTURES="${CMAKE_CURRENT_BINARY_DIR}/fixtures")

# partface_add_test(name [LABEL label] [ONE_PROCESS ctest_name] [GROUP ctest_name gtest_filter ...] sources...):
# label "render" marks suites that open an OpenGL context (the sanitizer run skips them: Mesa and X leak by
# design). Each discovered test runs in a process of its own, which builds the suite's shared fixture again;
# for a suite whose fixture costs more than its tests, ONE_PROCESS registers the whole executable as one
# CTest test, and each GROUP pair the tests matching a GoogleTest filter (the rest are discovered one by one;
# CMake >= 3.22, before it every test is discovered). A skipped test inside marks the CTest test skipped.
function(partface_add_test name)
  cmake_parse_arguments(ARG "" "LABEL;ONE_PROCESS" "GROUP" ${ARGN})
  add_executable(${name} ${ARG_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE partface_test_support GTest::gtest_main)
  target_compile_options(${name} PRIVATE -Wall -Wextra)
  set(label unit)
  if(ARG_LABEL)
    set(label ${ARG_LABEL})
  endif()
  set(one_process_props TIMEOUT 900 LABELS ${label} SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
  if(ARG_ONE_PROCESS)
    add_test(NAME ${ARG_ONE_PROCESS} COMMAND ${name})
    set_tests_properties(${ARG_ONE_PROCESS} PROPERTIES ${one_process_props})
    return()
  endif()
  set(grouped "")
  if(ARG_GROUP AND CMAKE_VERSION VERSION_GREATER_EQUAL 3.22)
    list(LENGTH ARG_GROUP n)
    math(EXPR last "${n} - 1")
    foreach(i RANGE 0 ${last} 2)
      math(EXPR j "${i} + 1")
      list(GET ARG_GROUP ${i} group_name)
      list(GET ARG_GROUP ${j} group_filter)
      add_test(NAME ${group_name} COMMAND ${name} --gtest_filter=${group_filter})
      set_tests_properties(${group_name} PROPERTIES ${one_process_props})
      list(APPEND grouped ${group_filter})
    endforeach()
    list(JOIN grouped ":" grouped)
    gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST TEST_FILTER "-${grouped}"
                         PROPERTIES TIMEOUT 900 LABELS ${label})
  else()
    gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST PROPERTIES TIMEOUT 900 LABELS ${label})
  endif()
endfunction()

partface_add_test(test_mesh test_mesh.cpp)
partface_add_test(test_io test_io.cpp)
target_link_libraries(test_io PRIVATE HDF5::HDF5)  # writes a malformed HDF5 file directly
partface_add_test(test_parts test_parts.cpp)
partface_add_test(test_measure test_measure.cpp)
partface_add_test(test_data test_data.cpp)
partface_add_test(test_annotate test_annotate.cpp)
partface_add_test(test_registration test_registration.cpp)
partface_add_test(test_pca test_pca.cpp)
partface_add_test(test_numerics test_numerics.cpp)
partface_add_test(test_blend test_blend.cpp GROUP Data/Blending/ict "Data/Blending.*/ict")
partface_add_test(test_model test_model.cpp GROUP IctModelFile "IctModelFile.*")
target_link_libraries(test_model PRIVATE HDF5::HDF5)  # patches a model file's counts directly
partface_add_test(test_select test_select.cpp)
partface_add_test(test_mapping test_mapping.cpp GROUP Data/Anthropometry/synthetic "Data/Anthropometry.*/synthetic"
                  Data/Anthropometry/ict "Data/Anthropometry.*/ict")
partface_add_test(test_edit test_edit.cpp)
partface_add_test(test_baselines test_baselines.cpp)
# Not in the sanitizer build: its fixture (every method on the ICT faces) takes 200-360 s there, so only the
# Release pass runs it.
if(NOT PARTFACE_SANITIZE)
  partface_add_test(test_experiments ONE_PROCESS IctExperiments test_experiments.cpp)
endif()

if(PARTFACE_BUILD_VIEWER)
  partface_add_test(test_viewer LABEL render test_viewer.cpp)
  find_package(X11 REQUIRED)  # the window test reads the X window's pixels back from the server
  target_link_libraries(test_viewer PRIVATE partface::viewer X11::X11)
  vtk_module_autoinit(TARGETS test_viewer MODULES ${VTK_LIBRARIES})

  partface_add_test(test_cli LABEL render test_cli.cpp)
  target_link_libraries(test_cli PRIVATE partface_app_common)  # the front end's own helpers, tested directly
  target_compile_definitions(test_cli PRIVATE PARTFACE_CLI="$<TARGET_FILE:partface>"
                                             PARTFACE_VIEW="$<TARGET_FILE:partface-view>")
  add_dependencies(test_cli partface partface-view)
endif()

if(PARTFACE_BUILD_BENCH)
  add_subdirectory(bench)
endif()

# scripts/run's install step (fake dpkg-query and apt-get on PATH: nothing is installed).
add_test(NAME Scripts.RunExplainsInstallConflicts
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scripts/test_run_install.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(Scripts.RunExplainsInstallConflicts PROPERTIES LABELS unit TIMEOUT 60)

# Source checks (tests/layering/*.cmake, run by cmake -P): on the tree, and on a planted violation in
# tests/layering/violating that each must refuse.
function(partface_add_source_check name script)
  add_test(NAME Layering.${name} COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR}
                                          -P ${CMAKE_CURRENT_SOURCE_DIR}/layering/${script})
  add_test(NAME Layering.APlanted${name}Violation
           COMMAND ${CMAKE_COMMAND} -DROOT=${CMAKE_CURRENT_SOURCE_DIR}/layering/violating
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/layering/${script})
  set_tests_properties(Layering.APlanted${name}Violation PROPERTIES WILL_FAIL TRUE)
  set_tests_properties(Layering.${name} Layering.APlanted${name}Violation PROPERTIES LABELS unit TIMEOUT 60)
endfunction()

# The layering is the build's (lib/CMakeLists.txt): an area compiles against its own headers and those of
# the areas it links. A planted include of an area above fails to compile; the same set-up with headers of
# the area and one below compiles (the control). The probes build on demand, one at a time.
foreach(probe upward_include downward_include)
  add_library(layering_${probe} OBJECT EXCLUDE_FROM_ALL layering/${probe}.cpp)
  target_link_libraries(layering_${probe} PRIVATE partface::mesh)
endforeach()
add_test(NAME Layering.AnUpwardIncludeFailsToCompile
         COMMAND ${CMAKE_COMMAND} --build ${PROJECT_BINARY_DIR} --target layering_upward_include)
set_tests_properties(Layering.AnUpwardIncludeFailsToCompile PROPERTIES
                     PASS_REGULAR_EXPRESSION "partface/blend/blender.hpp.? (No such file|file not found)")
add_test(NAME Layering.ADownwardIncludeCompiles
         COMMAND ${CMAKE_COMMAND} --build ${PROJECT_BINARY_DIR} --target layering_downward_include)
set_tests_properties(Layering.AnUpwardIncludeFailsToCompile Layering.ADownwardIncludeCompiles PROPERTIES
                     LABELS unit TIMEOUT 120 RESOURCE_LOCK build_tree)
partface_add_source_check(TheLibraryPrintsNothing check_silent_core.cmake)
partface_add_source_check(NoHistoryComments check_no_history.cmake)
