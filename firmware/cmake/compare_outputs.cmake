# cmake "-DEMULATOR=qemu-system-arm;...;-kernel" -DIMAGE=... -DHOST=... -P compare_outputs.cmake
cmake_minimum_required(VERSION 3.20)
# Runs the image in the emulator and the host float build of the same scenario, and compares the
# two outputs: the same lines and field names, and every integer field within the tolerance of
# its unit (its name's suffix).
#
# Tolerances. The two builds run the same float code and differ only in the rounding of a few
# operations: the target fuses a*b + c into one vfma (one rounding less), and newlib's expf,
# sinf, cosf in the plant may differ from glibc's by an ulp. Stick-slip friction and the dead
# band amplify such 1e-7 relative differences, but the stable loop keeps them bounded. Positions
# are compared tick by tick; currents as means over each print window, because the play-inverse
# compensation toggles I_ref by up to w = 0.3 A with the sensor noise (a single tick's current
# is chaotic in the last bits, its mean is not). The design itself runs on both (the reference
# feedforward's least-squares fit calls sinf, cosf, powf), so the two controllers' gains differ in
# their last bits too, and the friction stick points of the plateaus with them. The largest
# differences seen with the default design (printed below as "largest difference") were 155 nm
# in position and 40 µA in the window means. The bounds are three and sixty times those and still
# twenty times below what a real fault produces (the 10 µm residual requirement; a wrong sign,
# gain or skipped tick moves positions by tens of µm and currents by hundreds of mA).
set(tolerance_nm 500)    # positions, nm (stroke -2.5 .. +1.25 mm)
set(tolerance_ua 2500)   # currents, µA (range 0 .. 3 A)

foreach(var EMULATOR IMAGE HOST)
  if(NOT DEFINED ${var})
    message(FATAL_ERROR "compare_outputs.cmake: ${var} is not set")
  endif()
endforeach()

execute_process(COMMAND ${EMULATOR} ${IMAGE} OUTPUT_VARIABLE target RESULT_VARIABLE target_rc TIMEOUT 150)
execute_process(COMMAND ${HOST} OUTPUT_VARIABLE host RESULT_VARIABLE host_rc TIMEOUT 150)
if(NOT target_rc EQUAL 0 OR NOT host_rc EQUAL 0)
  message(FATAL_ERROR "exit codes: target ${target_rc}, host ${host_rc}\n--- target\n${target}--- host\n${host}")
endif()

# The text around the numbers must be identical.
string(REGEX REPLACE "=-?[0-9]+" "=#" target_shape "${target}")
string(REGEX REPLACE "=-?[0-9]+" "=#" host_shape "${host}")
if(NOT target_shape STREQUAL host_shape)
  message(FATAL_ERROR "the outputs differ in shape\n--- target\n${target}--- host\n${host}")
endif()

string(REGEX MATCHALL "[A-Za-z0-9_]+=-?[0-9]+" target_fields "${target}")
string(REGEX MATCHALL "[A-Za-z0-9_]+=-?[0-9]+" host_fields "${host}")
list(LENGTH host_fields count)
set(failures "")
set(units "")
math(EXPR last "${count} - 1")
foreach(i RANGE ${last})
  list(GET target_fields ${i} t)
  list(GET host_fields ${i} h)
  string(REGEX MATCH "^([A-Za-z0-9_]+)=(-?[0-9]+)$" _ "${t}")
  set(name "${CMAKE_MATCH_1}")
  set(t_value "${CMAKE_MATCH_2}")
  string(REGEX MATCH "=(-?[0-9]+)$" _ "${h}")
  set(h_value "${CMAKE_MATCH_1}")
  set(unit "exact")
  set(tolerance 0)
  if(name MATCHES "_([a-z0-9]+)$")
    if(DEFINED tolerance_${CMAKE_MATCH_1})
      set(unit "${CMAKE_MATCH_1}")
      set(tolerance ${tolerance_${unit}})
    endif()
  endif()
  math(EXPR difference "${t_value} - ${h_value}")
  if(difference LESS 0)
    math(EXPR difference "-${difference}")
  endif()
  if(NOT DEFINED largest_${unit} OR difference GREATER largest_${unit})
    set(largest_${unit} ${difference})
    list(APPEND units ${unit})
  endif()
  if(difference GREATER tolerance)
    list(APPEND failures "${name}: target ${t_value}, host ${h_value} (tolerance ${tolerance})")
  endif()
endforeach()
list(REMOVE_DUPLICATES units)
foreach(unit IN LISTS units)
  message(STATUS "largest difference (${unit}): ${largest_${unit}}")
endforeach()
if(failures)
  string(REPLACE ";" "\n" failures "${failures}")
  message(FATAL_ERROR "target and host disagree:\n${failures}")
endif()
message(STATUS "${count} fields agree within tolerance")
