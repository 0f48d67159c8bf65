# Included by the symbol checks (check_no_heap.cmake, check_no_soft_float.cmake): runs ${NM}
# --demangle on every file of FILES and appends to `found` each defined or referenced symbol
# whose name matches `pattern`; `check` names the check in messages.
set(found)
foreach(file IN LISTS FILES)
  execute_process(COMMAND ${NM} --demangle ${file}
    OUTPUT_VARIABLE symbols RESULT_VARIABLE rc ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${check} check: ${NM} failed on ${file}: ${err}")
  endif()
  string(REPLACE "\n" ";" lines "${symbols}")
  foreach(line IN LISTS lines)
    # "<address> <type> <name>" for defined symbols, "         U <name>" for undefined ones.
    if(line MATCHES "^[0-9a-fA-F ]+ [A-Za-z] (.+)$")
      if(CMAKE_MATCH_1 MATCHES "${pattern}")
        list(APPEND found "${CMAKE_MATCH_1}")
      endif()
    endif()
  endforeach()
endforeach()
list(LENGTH FILES count)
if(found)
  list(REMOVE_DUPLICATES found)
  string(REPLACE ";" ", " found "${found}")
endif()
