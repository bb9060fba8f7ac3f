# The Python module (pybind11 from Debian: pybind11-dev, python3-pybind11; numpy arrays in and out):
# built into <build>/python/partface (PYTHONPATH=build/python python3 -c "import partface"), installed into
# <prefix>/lib/python3.X/site-packages/partface, its tests (pytest) under CTest.
#
# The interpreter is Debian's (/usr/bin/python3, where python3-numpy and python3-pytest are), unless
# Python_EXECUTABLE is given: another python3 on the PATH (pyenv's, say) has neither.
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.10 CONFIG REQUIRED)

set(partface_python_dir ${PROJECT_BINARY_DIR}/python/partface)
pybind11_add_module(partface_python MODULE NO_EXTRAS src/partface_module.cpp)
set_target_properties(partface_python PROPERTIES OUTPUT_NAME _partface LIBRARY_OUTPUT_DIRECTORY ${partface_python_dir})
target_link_libraries(partface_python PRIVATE partface::core)
target_compile_options(partface_python PRIVATE -Wall -Wextra)
# The package's Python files beside the extension (copied at build time, so an edit of them is picked up).
set(partface_python_files partface/__init__.py)
foreach(f IN LISTS partface_python_files)
  add_custom_command(TARGET partface_python POST_BUILD
                     COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/${f}
                             ${PROJECT_BINARY_DIR}/python/${f})
endforeach()

set(PARTFACE_PYTHON_INSTALL_DIR
    ${CMAKE_INSTALL_LIBDIR}/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/site-packages
    CACHE STRING "Where cmake --install puts the partface package (relative to the prefix)")
install(TARGETS partface_python LIBRARY DESTINATION ${PARTFACE_PYTHON_INSTALL_DIR}/partface)
install(FILES ${partface_python_files} DESTINATION ${PARTFACE_PYTHON_INSTALL_DIR}/partface)

if(PARTFACE_BUILD_TESTS)
  # pytest on the built package: the default data (a model built by the partface command) and synthetic
  # meshes. PARTFACE_CLI names the command the tests compare the module with.
  add_test(NAME Python.Pytest
           COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(Python.Pytest PROPERTIES
    LABELS render TIMEOUT 600
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;PARTFACE_CLI=$<TARGET_FILE:partface>;PARTFACE_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
endif()
