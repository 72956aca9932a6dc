# Command-line tools, installed to bin/. They parse options with CLI11 and read valve files with
# nlohmann-json (Debian libcli11-dev, nlohmann-json3-dev); the library itself needs neither.
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
foreach(tool ehvalve-design ehvalve-sim)
  string(REPLACE "-" "_" source ${tool})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${source}.cpp)
    add_executable(${tool} ${source}.cpp)
    target_link_libraries(${tool} PRIVATE ehvalve::ehvalve ehvalve_warnings nlohmann_json::nlohmann_json CLI11::CLI11)
    install(TARGETS ${tool} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  endif()
endforeach()

# `ehvalve-sim report` draws its plots with plot_report.py, installed to share/ehvalve and found at
# run time relative to the executable (bin/../share/ehvalve), so an installed prefix can move.
# The build tree's binary uses the source tree's script (absolute, whatever the working directory:
# __FILE__ is relative under ccache's base_dir).
if(TARGET ehvalve-sim)
  set(plot_script_destination ${CMAKE_INSTALL_DATADIR}/ehvalve)
  # From the installed executable's directory to the script (../share/ehvalve/plot_report.py);
  # the same under any prefix while both directories are relative to it (GNUInstallDirs' default).
  file(RELATIVE_PATH plot_script_from_bin "${CMAKE_INSTALL_FULL_BINDIR}"
    "${CMAKE_INSTALL_FULL_DATADIR}/ehvalve/plot_report.py")
  target_compile_definitions(ehvalve-sim PRIVATE
    EHVALVE_PLOT_SCRIPT_FROM_BIN="${plot_script_from_bin}"
    EHVALVE_SOURCE_PLOT_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/plot_report.py"
    EHVALVE_BUILD_BIN_DIR="$<TARGET_FILE_DIR:ehvalve-sim>")
  install(PROGRAMS plot_report.py DESTINATION ${plot_script_destination})
endif()

# A user's own block plugged into the controller (a short program; not installed).
add_executable(custom_friction_compensation custom_friction_compensation.cpp)
target_link_libraries(custom_friction_compensation PRIVATE ehvalve::ehvalve ehvalve_warnings)

if(EHVALVE_BUILD_TESTS)
  # The program exits non-zero unless its figure is plausible (rms error < 50 um, delay < 3 ms).
  add_test(NAME "examples: a user-written friction compensation runs in closed loop"
    COMMAND custom_friction_compensation)
  set_tests_properties("examples: a user-written friction compensation runs in closed loop"
    PROPERTIES FAIL_REGULAR_EXPRESSION "nan|inf|invalid")
  # The tools as a user meets them: bad input, and sharded Monte Carlo studies.
  add_test(NAME "tools: every bad input is one line, a non-zero exit and no output"
    COMMAND bash ${PROJECT_SOURCE_DIR}/tests/tools/cli_errors.sh $<TARGET_FILE:ehvalve-sim> $<TARGET_FILE:ehvalve-design>)
  add_test(NAME "tools: montecarlo shards merge to the whole study's result"
    COMMAND bash ${PROJECT_SOURCE_DIR}/tests/tools/montecarlo_shards.sh $<TARGET_FILE:ehvalve-sim>)
  add_test(NAME "tools: --coil-commissioning selects the regulator's L, and metrics.json says which"
    COMMAND bash ${PROJECT_SOURCE_DIR}/tests/tools/coil_commissioning.sh $<TARGET_FILE:ehvalve-sim>)
  add_test(NAME "tools: report runs at the paper's pressures or --pressure-bar, and warns of a file's unused one"
    COMMAND bash ${PROJECT_SOURCE_DIR}/tests/tools/report_pressures.sh $<TARGET_FILE:ehvalve-sim>)
  # The build tree's binary plots with the source tree's script (the installed one: tools/test.sh).
  string(REGEX REPLACE "([][+.*?()^$|\\])" "\\\\\\1" source_script_regex
    "${CMAKE_CURRENT_SOURCE_DIR}/plot_report.py")
  add_test(NAME "tools: the build tree's ehvalve-sim report plots with the source tree's script"
    COMMAND ehvalve-sim report --help)
  set_tests_properties("tools: the build tree's ehvalve-sim report plots with the source tree's script"
    PROPERTIES PASS_REGULAR_EXPRESSION "default ${source_script_regex} ")
endif()
