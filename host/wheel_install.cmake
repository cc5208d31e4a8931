# The wheel's contents under dualarm_vdc/_native (dualarm_vdc.core.paths finds them there): the libraries the
# bindings load, the controller process and the plant host, the preprocessed headers, the lcm-gen Python
# types, the DBCs and the scenario and sweep files.
set(_dst dualarm_vdc/_native)
install(TARGETS vdc_f_shared vdc_d_shared vdc_f3_shared vdc_d3_shared dp_plant dp_sim_f dp_sim_d LIBRARY DESTINATION ${_dst})
if(VDC_BUILD_Q)   # the fixed-point build (docs/fixed-point.md)
  install(TARGETS vdc_q3_shared dp_sim_q3 LIBRARY DESTINATION ${_dst})
  install(TARGETS vdc_ctrl_app_q3 RUNTIME DESTINATION ${_dst})
  set_target_properties(vdc_ctrl_app_q3 PROPERTIES INSTALL_RPATH "$ORIGIN/../../lib")
endif()
# liblcm comes from the lcm wheel, a dependency, installed beside this package in site-packages/lib
install(TARGETS vdc_ctrl_app dp_hil RUNTIME DESTINATION ${_dst})
set_target_properties(vdc_ctrl_app dp_hil PROPERTIES INSTALL_RPATH "$ORIGIN/../../lib")
install(DIRECTORY ${CMAKE_BINARY_DIR}/gen/include/ DESTINATION ${_dst}/include)
install(DIRECTORY ${LCM_GEN_DIR}/python/ DESTINATION ${_dst}/lcm)
install(FILES ${CMAKE_CURRENT_SOURCE_DIR}/../firmware/can/dualarm_vdc.dbc ${CMAKE_CURRENT_SOURCE_DIR}/../firmware/can/dualarm_vdc_fd.dbc
        DESTINATION ${_dst}/can)
install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/scenarios/ DESTINATION ${_dst}/scenarios)
install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/sweeps/ DESTINATION ${_dst}/sweeps)
