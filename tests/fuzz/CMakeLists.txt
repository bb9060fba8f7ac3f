# libFuzzer targets (clang): the readers of the project's own formats. Built by the "asan" preset and run
# by .ci/fuzz (about 30 s each in CI, longer by hand); seeds come from make_fuzz_seeds.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "PARTFACE_FUZZ needs clang (cmake --preset asan)")
endif()

# The helpers (temporary input files, the small grid) compiled once; the coverage that guides the fuzzer is
# the core's (lib/CMakeLists.txt), not theirs.
add_library(partface_fuzz_support STATIC fuzz_support.cpp)
target_link_libraries(partface_fuzz_support PUBLIC partface::core)

add_executable(make_fuzz_seeds make_fuzz_seeds.cpp)
target_link_libraries(make_fuzz_seeds PRIVATE partface_fuzz_support)

foreach(target manifest mask landmarks model_file)
  add_executable(fuzz_${target} fuzz_${target}.cpp)
  target_link_libraries(fuzz_${target} PRIVATE partface_fuzz_support)
  target_compile_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
endforeach()
