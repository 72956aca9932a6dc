# cmake -DNM=... -DOBJDUMP=... -DIMAGE=... -DTICK_SYMBOL=... -P check_symbols.cmake
cmake_minimum_required(VERSION 3.20)
# 1. The image's symbol table holds no allocator, no exception machinery and no RTTI (the link
#    already fails on an allocation, since no _sbrk is provided; this names what crept in).
# 2. The tick is a leaf: its disassembly branches only inside itself, so it calls no libm
#    function (expf, tanhf, sqrtf, ...) and no soft-double helper (__aeabi_d*, __aeabi_f2d).
foreach(var NM OBJDUMP IMAGE TICK_SYMBOL)
  if(NOT DEFINED ${var})
    message(FATAL_ERROR "check_symbols.cmake: ${var} is not set")
  endif()
endforeach()

execute_process(COMMAND ${NM} ${IMAGE} OUTPUT_VARIABLE symbols RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "${NM} ${IMAGE} failed")
endif()
set(forbidden
  "malloc" "_malloc_r" "calloc" "_calloc_r" "realloc" "_realloc_r" "_sbrk" "_sbrk_r"
  "_Znwj" "_Znaj" "_ZnwjRKSt9nothrow_t" "_ZnajRKSt9nothrow_t" "_ZnwjSt11align_val_t"
  "__cxa_allocate_exception" "__cxa_throw" "__cxa_begin_catch" "__gxx_personality_v0"
  "__aeabi_unwind_cpp_pr0" "__aeabi_unwind_cpp_pr1" "_Unwind_Resume" "__cxa_pure_virtual")
set(found "")
string(REPLACE "\n" ";" lines "${symbols}")
foreach(line IN LISTS lines)
  if(line MATCHES "^[0-9a-fA-F ]+ [A-Za-z] (.+)$")
    set(name "${CMAKE_MATCH_1}")
    # typeinfo objects and names (RTTI) are _ZTI*/_ZTS*, whatever the type.
    if(name IN_LIST forbidden OR name MATCHES "^_ZT[IS]")
      list(APPEND found "${name}")
    endif()
  endif()
endforeach()
if(found)
  message(FATAL_ERROR "forbidden symbols in ${IMAGE}: ${found}")
endif()
message(STATUS "symbol table: no allocator, exception or RTTI symbol")

execute_process(COMMAND ${OBJDUMP} -d --no-show-raw-insn --disassemble=${TICK_SYMBOL} ${IMAGE}
  OUTPUT_VARIABLE disassembly RESULT_VARIABLE rc)
if(NOT rc EQUAL 0 OR NOT disassembly MATCHES "<${TICK_SYMBOL}>:")
  message(FATAL_ERROR "no disassembly of ${TICK_SYMBOL} in ${IMAGE}")
endif()
string(REPLACE "\n" ";" lines "${disassembly}")
set(instructions 0)
set(outside "")
foreach(line IN LISTS lines)
  if(line MATCHES "^ +[0-9a-f]+:\t")
    math(EXPR instructions "${instructions} + 1")
    # A branch or call to another symbol is printed as <other> or <other+0x..>.
    if(line MATCHES "<([^>+]+)(\\+0x[0-9a-f]+)?>" AND NOT CMAKE_MATCH_1 STREQUAL TICK_SYMBOL)
      list(APPEND outside "${line}")
    endif()
  endif()
endforeach()
if(outside)
  string(REPLACE ";" "\n" outside "${outside}")
  message(FATAL_ERROR "${TICK_SYMBOL} is not a leaf (libm, helper or other call):\n${outside}")
endif()
message(STATUS "${TICK_SYMBOL}: a leaf of ${instructions} instructions (no call, no libm, no double)")
