# libFuzzer targets (clang): the readers of the project's own formats. Built by the "asan" preset and run
# by .ci/fuzz (about 30 s each in CI, longer by hand); seeds come from make_fuzz_seeds.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "PARTFACE_FUZZ needs clang (cmake --preset asan)")
endif()

add_executable(make_fuzz_seeds make_fuzz_seeds.cpp fuzz_support.cpp)
target_link_libraries(make_fuzz_seeds PRIVATE partface::core)

foreach(target manifest mask landmarks model_file)
  add_executable(fuzz_${target} fuzz_${target}.cpp fuzz_support.cpp)
  target_link_libraries(fuzz_${target} PRIVATE partface::core)
  target_compile_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
endforeach()
