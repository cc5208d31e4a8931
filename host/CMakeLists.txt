# Host build: the firmware library (float and double), the plant simulator
# and the in-process lockstep loop. `make build` configures this into build/host.
cmake_minimum_required(VERSION 3.16)
project(dualarm_host C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
enable_testing()
# the firmware's cmocka tests are part of the host build's ctest (the wheel's build turns them off)
option(VDC_BUILD_TESTS "Build the firmware's cmocka unit tests" ON)
add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/../firmware firmware)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
set(DP_WARN -Wall -Wextra -Werror -Wshadow -Wno-unused-parameter)
option(DP_WHEEL "The wheel's build (scikit-build-core): generate the LCM and CAN code here, no tests, install into the package" OFF)
if(DP_WHEEL)
  include(wheel.cmake)   # sets LCM_GEN_DIR, CAN_GEN_DIR, LCM_INCLUDE_DIR, LCM_LIB_DIR from the build environment
endif()
set(LCM_GEN_DIR ${CMAKE_CURRENT_SOURCE_DIR}/../build/lcm CACHE PATH "lcm-gen output (make lcm-types)")
set(LCM_INCLUDE_DIR "" CACHE PATH "directory holding lcm/lcm_coretypes.h (the lcm wheel's include/)")

# The plant: C++17/Eigen, C API in plant/dp_plant.h.
add_library(dp_plant_obj OBJECT plant/arm_dynamics.cpp plant/planar_arm.cpp plant/plant.cpp plant/dp_plant_capi.cpp
            plant/spatial_chain.cpp)
target_include_directories(dp_plant_obj PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/plant)
target_link_libraries(dp_plant_obj PUBLIC Eigen3::Eigen)
target_compile_options(dp_plant_obj PRIVATE ${DP_WARN} -O3 -fno-math-errno)
add_library(dp_plant SHARED $<TARGET_OBJECTS:dp_plant_obj>)
target_link_libraries(dp_plant PUBLIC Eigen3::Eigen)

# The in-process lockstep loop, once per controller scalar. The controller
# library is linked in statically and its symbols are kept private
# (--exclude-libs), so both variants can be loaded into one process.
if(NOT LCM_INCLUDE_DIR)
  message(FATAL_ERROR "set LCM_INCLUDE_DIR to the directory holding lcm/lcm_coretypes.h")
endif()
set(_dp_sim_variants f d)
if(VDC_BUILD_Q)
  list(APPEND _dp_sim_variants q3)   # the fixed-point planar3 controller (docs/fixed-point.md)
endif()
foreach(variant ${_dp_sim_variants})
  add_library(dp_sim_${variant} SHARED sim/dp_sim.cpp sim/lcm_log.cpp)
  target_include_directories(dp_sim_${variant} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/sim ${LCM_GEN_DIR}/cpp)
  target_include_directories(dp_sim_${variant} SYSTEM PRIVATE ${LCM_INCLUDE_DIR})
  target_link_libraries(dp_sim_${variant} PRIVATE dp_plant_obj vdc_${variant})
  target_compile_options(dp_sim_${variant} PRIVATE ${DP_WARN} -O2)
  target_link_options(dp_sim_${variant} PRIVATE -Wl,--exclude-libs,ALL)
endforeach()

# make bench: the benchmark links Pinocchio's headers and MuJoCo's library
# from the Python wheels (PIN_INCLUDE_DIR, MUJOCO_DIR); off unless asked for.
option(DP_BENCH "Build the benchmark (needs Pinocchio headers and MuJoCo)" OFF)
if(DP_BENCH)
  set(PIN_INCLUDE_DIR "" CACHE PATH "Pinocchio's include directory (the pin wheel's cmeel.prefix/include)")
  set(MUJOCO_DIR "" CACHE PATH "the mujoco wheel's package directory (include/ and libmujoco.so.*)")
  file(GLOB MUJOCO_LIB ${MUJOCO_DIR}/libmujoco.so*)
  add_executable(dp_bench bench/bench.cpp)
  target_include_directories(dp_bench SYSTEM PRIVATE ${PIN_INCLUDE_DIR} ${MUJOCO_DIR}/include)
  target_link_libraries(dp_bench PRIVATE dp_plant_obj vdc_f ${MUJOCO_LIB})
  # the definitions pinocchio::pinocchio_headers exports (its CMake package needs boost and coal)
  target_compile_definitions(dp_bench PRIVATE BOOST_MPL_LIMIT_LIST_SIZE=30 BOOST_MPL_LIMIT_VECTOR_SIZE=30
                             BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS BOOST_FUSION_INVOKE_MAX_ARITY=12)
  target_compile_options(dp_bench PRIVATE -O2 -DNDEBUG -Wno-deprecated-declarations)
  set_target_properties(dp_bench PROPERTIES BUILD_RPATH ${MUJOCO_DIR})
endif()

# The controller as a POSIX process (host-in-the-loop): the firmware's float
# library, the platform layer of firmware/platform/posix, lcm-gen's C types
# and liblcm from the lcm wheel.
set(LCM_LIB_DIR "" CACHE PATH "directory holding liblcm.so (the lcm wheel's lib/)")
file(GLOB LCM_GEN_C ${LCM_GEN_DIR}/c/*.c)
set(POSIX_DIR ${CMAKE_CURRENT_SOURCE_DIR}/../firmware/platform/posix)
set(CAN_GEN_DIR ${CMAKE_CURRENT_SOURCE_DIR}/../build/can CACHE PATH "cantools output (make can-codec)")
find_package(Threads REQUIRED)
add_executable(vdc_ctrl_app ${POSIX_DIR}/main.c ${POSIX_DIR}/app.c ${POSIX_DIR}/app_posix.c ${POSIX_DIR}/app_msgs.c ${POSIX_DIR}/params_file.c
               ${POSIX_DIR}/link_lcm.c ${POSIX_DIR}/link_can.c ${POSIX_DIR}/param_rx.c ${POSIX_DIR}/param_app.c ${POSIX_DIR}/sha256.c ${POSIX_DIR}/can_rx.c ${POSIX_DIR}/can_fd.c ${POSIX_DIR}/can_crc.c ${POSIX_DIR}/persist_file.c
               ${CAN_GEN_DIR}/dualarm_vdc.c ${CAN_GEN_DIR}/dualarm_vdc_fd.c ${LCM_GEN_C})
target_include_directories(vdc_ctrl_app PRIVATE ${POSIX_DIR} ${LCM_GEN_DIR}/c ${CAN_GEN_DIR})
target_include_directories(vdc_ctrl_app SYSTEM PRIVATE ${LCM_INCLUDE_DIR})
find_library(LCM_LIB lcm PATHS ${LCM_LIB_DIR} NO_DEFAULT_PATH REQUIRED)
target_link_libraries(vdc_ctrl_app PRIVATE vdc_f ${LCM_LIB} Threads::Threads)
set_target_properties(vdc_ctrl_app PROPERTIES BUILD_RPATH ${LCM_LIB_DIR})
target_compile_options(vdc_ctrl_app PRIVATE -Wall -Wextra -Werror -Wno-unused-parameter)

# The same controller process on the fixed-point build (vdc_q3: Q31.32, the planar3 preset, docs/fixed-point.md):
# its platform sources compiled as C++ through wrappers that keep C linkage, as the library's are
if(VDC_BUILD_Q)
  set(_app_q_sources)
  foreach(src main.c app.c app_posix.c app_msgs.c params_file.c link_lcm.c link_can.c param_rx.c param_app.c sha256.c
              can_rx.c can_fd.c can_crc.c persist_file.c)
    set(_w ${CMAKE_CURRENT_BINARY_DIR}/app_q/${src}.cpp)
    file(CONFIGURE OUTPUT ${_w} CONTENT "/* generated: ${src} compiled as C++ for the fixed-point build */\nextern \"C\" {\n#include \"${POSIX_DIR}/${src}\"\n}\n")
    list(APPEND _app_q_sources ${_w})
  endforeach()
  add_executable(vdc_ctrl_app_q3 ${_app_q_sources} ${CAN_GEN_DIR}/dualarm_vdc.c ${CAN_GEN_DIR}/dualarm_vdc_fd.c ${LCM_GEN_C})
  target_include_directories(vdc_ctrl_app_q3 PRIVATE ${POSIX_DIR} ${LCM_GEN_DIR}/c ${CAN_GEN_DIR})
  target_include_directories(vdc_ctrl_app_q3 SYSTEM PRIVATE ${LCM_INCLUDE_DIR})
  target_link_libraries(vdc_ctrl_app_q3 PRIVATE vdc_q3 ${LCM_LIB} Threads::Threads)
  set_target_properties(vdc_ctrl_app_q3 PROPERTIES BUILD_RPATH ${LCM_LIB_DIR})
  target_compile_options(vdc_ctrl_app_q3 PRIVATE -Wall -Wextra -Werror -Wno-unused-parameter -Wno-missing-field-initializers)
endif()

# The plant host of host-in-the-loop (host/hil): the plant, one transport
# (LCM with the lcm-gen C++ types, or CAN over slcan / SocketCAN with the
# cantools codec), the real-time clock, fault injection and the log.
add_executable(dp_hil hil/dp_hil.cpp hil/faults.cpp hil/log_ring.cpp hil/rt.cpp hil/transport_lcm.cpp
               hil/transport_can.cpp ${POSIX_DIR}/params_file.c ${POSIX_DIR}/can_crc.c ${CAN_GEN_DIR}/dualarm_vdc.c)
target_include_directories(dp_hil PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/hil ${CMAKE_CURRENT_SOURCE_DIR}/sim ${LCM_GEN_DIR}/cpp ${POSIX_DIR} ${CAN_GEN_DIR})
target_include_directories(dp_hil SYSTEM PRIVATE ${LCM_INCLUDE_DIR})
target_link_libraries(dp_hil PRIVATE dp_plant_obj vdc_f ${LCM_LIB} Threads::Threads)
set_target_properties(dp_hil PROPERTIES BUILD_RPATH ${LCM_LIB_DIR})
target_compile_options(dp_hil PRIVATE $<$<COMPILE_LANGUAGE:CXX>:${DP_WARN}> -O2)

if(DP_WHEEL)
  include(wheel_install.cmake)
  return()
endif()

# The firmware's CAN codec as a command-line tool for the cross-language tests.
add_executable(can_codec_tool ${CMAKE_CURRENT_SOURCE_DIR}/../tests/c/can_codec_tool.c ${POSIX_DIR}/can_crc.c
               ${CAN_GEN_DIR}/dualarm_vdc.c)
target_include_directories(can_codec_tool PRIVATE ${POSIX_DIR} ${CAN_GEN_DIR})
target_compile_options(can_codec_tool PRIVATE -Wall -Wextra -Werror)

# cmocka: the controller's CAN frame-set assembly (float build, as the controller process)
add_executable(test_can_rx ${CMAKE_CURRENT_SOURCE_DIR}/../tests/c/posix/test_can_rx.c ${POSIX_DIR}/can_rx.c ${POSIX_DIR}/can_crc.c
               ${CAN_GEN_DIR}/dualarm_vdc.c)
target_include_directories(test_can_rx PRIVATE ${POSIX_DIR} ${CAN_GEN_DIR})
target_link_libraries(test_can_rx PRIVATE vdc_f cmocka)
target_compile_options(test_can_rx PRIVATE -Wall -Wextra -Werror)
add_test(NAME test_can_rx COMMAND test_can_rx)
# cmocka: the fixed-point build's CAN decode and torque encode (can_rx.c on vdc_q3, as C++ like vdc_ctrl_app_q3)
if(VDC_BUILD_Q)
  set(_can_q_sources)
  foreach(src ${CMAKE_CURRENT_SOURCE_DIR}/../tests/c/posix/test_can_q.c ${POSIX_DIR}/can_rx.c ${POSIX_DIR}/can_crc.c)
    get_filename_component(_n ${src} NAME)
    set(_w ${CMAKE_CURRENT_BINARY_DIR}/can_q/${_n}.cpp)
    file(CONFIGURE OUTPUT ${_w} CONTENT "/* generated: ${_n} compiled as C++ for the fixed-point build */\nextern \"C\" {\n#include \"${src}\"\n}\n")
    list(APPEND _can_q_sources ${_w})
  endforeach()
  add_executable(test_can_q ${_can_q_sources} ${CAN_GEN_DIR}/dualarm_vdc.c)
  target_include_directories(test_can_q PRIVATE ${POSIX_DIR} ${CAN_GEN_DIR})
  target_link_libraries(test_can_q PRIVATE vdc_q3 cmocka)
  target_compile_options(test_can_q PRIVATE -Wall -Wextra -Werror -Wno-missing-field-initializers)
  add_test(NAME test_can_q COMMAND test_can_q)
endif()
# cmocka: the same for the CAN FD frames
add_executable(test_can_fd ${CMAKE_CURRENT_SOURCE_DIR}/../tests/c/posix/test_can_fd.c ${POSIX_DIR}/can_fd.c ${POSIX_DIR}/can_rx.c
               ${POSIX_DIR}/can_crc.c ${CAN_GEN_DIR}/dualarm_vdc.c ${CAN_GEN_DIR}/dualarm_vdc_fd.c)
target_include_directories(test_can_fd PRIVATE ${POSIX_DIR} ${CAN_GEN_DIR})
target_link_libraries(test_can_fd PRIVATE vdc_f cmocka)
target_compile_options(test_can_fd PRIVATE -Wall -Wextra -Werror)
add_test(NAME test_can_fd COMMAND test_can_fd)

# cmocka: the board's parameter path (maintenance, staging, HMAC-SHA256 tag, version)
add_executable(test_param_rx ${CMAKE_CURRENT_SOURCE_DIR}/../tests/c/posix/test_param_rx.c ${POSIX_DIR}/param_rx.c ${POSIX_DIR}/sha256.c)
target_include_directories(test_param_rx PRIVATE ${POSIX_DIR})
target_link_libraries(test_param_rx PRIVATE cmocka)
target_compile_options(test_param_rx PRIVATE -Wall -Wextra -Werror -Wconversion -Wno-sign-conversion)
add_test(NAME test_param_rx COMMAND test_param_rx)
# the MAC against Python's hashlib/hmac on random inputs (tests/python/test_param_path.py)
add_executable(prx_tag ${CMAKE_CURRENT_SOURCE_DIR}/../tests/c/posix/prx_tag.c ${POSIX_DIR}/param_rx.c ${POSIX_DIR}/sha256.c)
target_include_directories(prx_tag PRIVATE ${POSIX_DIR})
target_compile_options(prx_tag PRIVATE -Wall -Wextra -Werror)

# The A/B state store under SIGKILL (tests/python/test_persist.py): a writer that stores
# slot after slot in slow pieces, and a loader that checks what survives
add_executable(persist_stress ${CMAKE_CURRENT_SOURCE_DIR}/../tests/c/posix/persist_stress.c ${POSIX_DIR}/persist_file.c)
target_include_directories(persist_stress PRIVATE ${POSIX_DIR})
target_link_libraries(persist_stress PRIVATE vdc_f Threads::Threads)
target_compile_options(persist_stress PRIVATE -Wall -Wextra -Werror)

# make hil-bench: the LCM transport's own round-trip floor (two processes, nothing else)
add_executable(lcm_pingpong hil/lcm_pingpong.cpp hil/rt.cpp)
target_include_directories(lcm_pingpong PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/hil)
target_include_directories(lcm_pingpong SYSTEM PRIVATE ${LCM_INCLUDE_DIR})
target_link_libraries(lcm_pingpong PRIVATE ${LCM_LIB} Threads::Threads)
set_target_properties(lcm_pingpong PROPERTIES BUILD_RPATH ${LCM_LIB_DIR})
target_compile_options(lcm_pingpong PRIVATE ${DP_WARN} -O2)

# cmocka: the STM32F405 port's bxCAN driver against a register-level fake (QEMU models no bxCAN); the
# register layout generated from the part's SVD (build/svd), the identifiers from the DBC (build/can)
set(STM32_DIR ${CMAKE_CURRENT_SOURCE_DIR}/../firmware/targets/stm32f405)
# cmocka: the STM32F405's flash driver and A/B store against a register-level fake, with power cuts
add_executable(test_flash_store ${CMAKE_CURRENT_SOURCE_DIR}/../tests/c/stm32/test_flash_store.c ${STM32_DIR}/flash_f4.c
               ${STM32_DIR}/flash_store_f4.c ${STM32_DIR}/../common/flash_store.c)
target_include_directories(test_flash_store PRIVATE ${STM32_DIR} ${STM32_DIR}/../common ${CMAKE_CURRENT_SOURCE_DIR}/../build/svd)
target_link_libraries(test_flash_store PRIVATE vdc_f cmocka)
target_compile_options(test_flash_store PRIVATE -Wall -Wextra -Werror)
add_test(NAME test_flash_store COMMAND test_flash_store)
add_executable(test_bxcan ${CMAKE_CURRENT_SOURCE_DIR}/../tests/c/stm32/test_bxcan.c ${STM32_DIR}/bxcan.c)
target_include_directories(test_bxcan PRIVATE ${STM32_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/../build/svd ${CAN_GEN_DIR})
target_link_libraries(test_bxcan PRIVATE cmocka)
target_compile_options(test_bxcan PRIVATE -Wall -Wextra -Werror)
add_test(NAME test_bxcan COMMAND test_bxcan)
add_executable(test_clock ${CMAKE_CURRENT_SOURCE_DIR}/../tests/c/stm32/test_clock.c ${STM32_DIR}/clock.c)
target_include_directories(test_clock PRIVATE ${STM32_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/../build/svd)
target_link_libraries(test_clock PRIVATE cmocka)
target_compile_options(test_clock PRIVATE -Wall -Wextra -Werror)
add_test(NAME test_clock COMMAND test_clock)
