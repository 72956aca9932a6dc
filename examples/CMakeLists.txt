# Command-line tools, installed to bin/.
foreach(tool ehvalve-design ehvalve-sim)
  string(REPLACE "-" "_" source ${tool})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${source}.cpp)
    add_executable(${tool} ${source}.cpp)
    target_link_libraries(${tool} PRIVATE ehvalve::ehvalve ehvalve_warnings)
    install(TARGETS ${tool} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  endif()
endforeach()
