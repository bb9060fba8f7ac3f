# Comments say why, not when: no history notes ("issue N") in lib/, viewer/ or tests/ (the issue tracker and
# the commit log hold the history). Run: cmake -DROOT=<source dir> -P check_no_history.cmake
if(NOT ROOT)
  message(FATAL_ERROR "pass -DROOT=<source dir>")
endif()
file(GLOB_RECURSE files "${ROOT}/lib/*.cpp" "${ROOT}/lib/*.hpp" "${ROOT}/viewer/*.cpp" "${ROOT}/viewer/*.hpp"
     "${ROOT}/tests/*.cpp" "${ROOT}/tests/*.hpp" "${ROOT}/lib/*.txt" "${ROOT}/viewer/*.txt"
     "${ROOT}/tests/*.txt")
set(found "")
foreach(f IN LISTS files)
  file(RELATIVE_PATH rel "${ROOT}" "${f}")
  if(rel MATCHES "^tests/layering/violating/")  # the planted violations, checked on their own
    continue()
  endif()
  file(STRINGS "${f}" lines REGEX "(//|#).*[Ii]ssues? #?[0-9]")
  foreach(line IN LISTS lines)
    list(APPEND found "${rel}: ${line}")
  endforeach()
endforeach()
if(found)
  list(JOIN found "\n  " text)
  message(FATAL_ERROR "comments that record history (say why, not which issue):\n  ${text}")
endif()
list(LENGTH files n)
message(STATUS "no history comments: ${n} files")
