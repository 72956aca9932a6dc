# cmake -DNM=... -DOBJDUMP=... -DIMAGE=... -DTICK_OBJECT=... -DTICK_SYMBOL=... -P check_symbols.cmake
cmake_minimum_required(VERSION 3.20)
# 1. The image's symbol table holds no allocator, no exception machinery and no RTTI (the link
#    already fails on an allocation, since no _sbrk is provided; this names what crept in).
# 2. The controller's translation unit (its tick, reset and configure, with every template of the
#    library they instantiate) needs no symbol from outside but memcpy/memset: no libm function
#    (expf, tanhf, sqrtf, ...), no soft-double helper (__aeabi_dadd, __aeabi_f2d, ...).
# 3. Whether the tick is a leaf, and its static instruction count (information).
foreach(var NM OBJDUMP IMAGE TICK_OBJECT TICK_SYMBOL)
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

execute_process(COMMAND ${NM} -u ${TICK_OBJECT} OUTPUT_VARIABLE undefined RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "${NM} -u ${TICK_OBJECT} failed")
endif()
string(REGEX MATCHALL "[^ \n]+\n" names "${undefined}")
set(outside "")
set(needed "")
foreach(name IN LISTS names)
  string(STRIP "${name}" name)
  list(APPEND needed "${name}")
  if(NOT name MATCHES "^(memcpy|memset|memmove|__aeabi_mem(cpy|move|set|clr)[48]?)$")
    list(APPEND outside "${name}")
  endif()
endforeach()
if(outside)
  message(FATAL_ERROR "the controller needs symbols from outside (libm, helpers): ${outside}")
endif()
message(STATUS "controller object: no libm, no soft-double helper, no allocator (needs only: ${needed})")

execute_process(COMMAND ${OBJDUMP} -d --no-show-raw-insn --disassemble=${TICK_SYMBOL} ${IMAGE}
  OUTPUT_VARIABLE disassembly RESULT_VARIABLE rc)
if(NOT rc EQUAL 0 OR NOT disassembly MATCHES "<${TICK_SYMBOL}>:")
  message(FATAL_ERROR "no disassembly of ${TICK_SYMBOL} in ${IMAGE}")
endif()
string(REGEX MATCHALL "\n +[0-9a-f]+:\t" instructions "${disassembly}")
list(LENGTH instructions count)
if(disassembly MATCHES "\tbl[x]?\t")
  message(STATUS "${TICK_SYMBOL}: ${count} instructions, with calls")
else()
  message(STATUS "${TICK_SYMBOL}: a leaf of ${count} instructions")
endif()
