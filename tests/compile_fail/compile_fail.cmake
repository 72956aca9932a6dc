# Compile-time design checks (docs/MODEL.md §4.2): a constexpr design with γ outside (0, 1] or an
# unstable predictor must not compile; the valid one must. Run at configure time by try_compile;
# included from tests/CMakeLists.txt (needs the ehvalve target's include directory and Eigen).
# Each failing case must fail with its own diagnostic (a failure for any other reason, say a
# typo or gains rejected before the stability test, is an error of the test).
set(ehvalve_design_labels valid gamma_out_of_range unstable_predictor)  # EHVALVE_DESIGN 0, 1, 2
set(ehvalve_design_diagnostics ""
  "complementary_eigenvalue_outside_0_1_or_free_gain_outside_its_interval"
  "ehvalve design check: the predictor is unstable")
foreach(define RANGE 2)
  list(GET ehvalve_design_labels ${define} label)
  list(GET ehvalve_design_diagnostics ${define} diagnostic)
  if(define EQUAL 0)
    set(expected TRUE)
  else()
    set(expected FALSE)
  endif()
  try_compile(ehvalve_design_${label}
    ${CMAKE_CURRENT_BINARY_DIR}/compile_fail/${label}
    SOURCES ${CMAKE_CURRENT_LIST_DIR}/design_check.cpp
    CMAKE_FLAGS "-DINCLUDE_DIRECTORIES=${PROJECT_SOURCE_DIR}/include"
    COMPILE_DEFINITIONS -DEHVALVE_DESIGN=${define}
    LINK_LIBRARIES Eigen3::Eigen
    CXX_STANDARD 20
    OUTPUT_VARIABLE ehvalve_design_output)
  if(expected AND NOT ehvalve_design_${label})
    message(FATAL_ERROR "compile_fail: the ${label} design should compile:\n${ehvalve_design_output}")
  elseif(NOT expected AND ehvalve_design_${label})
    message(FATAL_ERROR "compile_fail: the ${label} design compiled; its static check is missing")
  elseif(NOT expected)
    string(FIND "${ehvalve_design_output}" "${diagnostic}" at)
    if(at EQUAL -1)
      message(FATAL_ERROR "compile_fail: the ${label} design failed without the diagnostic "
                          "\"${diagnostic}\":\n${ehvalve_design_output}")
    endif()
  endif()
  if(expected)
    message(STATUS "compile_fail: ${label} design compiles as expected")
  else()
    message(STATUS "compile_fail: ${label} design fails as expected: \"${diagnostic}\"")
  endif()
endforeach()

# A wrong block in a controller's composition: one concept failure, named.
set(ehvalve_composition_labels valid_composition wrong_compensation wrong_dead_band)
set(ehvalve_composition_diagnostics "" "CurrentCompensation" "DeadBandCompensator")
foreach(define RANGE 2)
  list(GET ehvalve_composition_labels ${define} label)
  list(GET ehvalve_composition_diagnostics ${define} diagnostic)
  try_compile(ehvalve_composition_${label}
    ${CMAKE_CURRENT_BINARY_DIR}/compile_fail/${label}
    SOURCES ${CMAKE_CURRENT_LIST_DIR}/composition_check.cpp
    CMAKE_FLAGS "-DINCLUDE_DIRECTORIES=${PROJECT_SOURCE_DIR}/include"
    COMPILE_DEFINITIONS -DEHVALVE_COMPOSITION=${define}
    CXX_STANDARD 20
    OUTPUT_VARIABLE ehvalve_composition_output)
  if(define EQUAL 0)
    if(NOT ehvalve_composition_${label})
      message(FATAL_ERROR "compile_fail: the ${label} should compile:\n${ehvalve_composition_output}")
    endif()
    message(STATUS "compile_fail: ${label} compiles as expected")
  else()
    if(ehvalve_composition_${label})
      message(FATAL_ERROR "compile_fail: the ${label} compiled; its concept check is missing")
    endif()
    string(FIND "${ehvalve_composition_output}" "${diagnostic}" at)
    if(at EQUAL -1)
      message(FATAL_ERROR "compile_fail: the ${label} failed without naming \"${diagnostic}\":\n"
                          "${ehvalve_composition_output}")
    endif()
    message(STATUS "compile_fail: ${label} fails as expected on \"${diagnostic}\"")
  endif()
endforeach()
