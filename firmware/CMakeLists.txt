cmake_minimum_required(VERSION 3.16)
project(dualarm_vdc C)

set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

option(VDC_BUILD_TESTS "Build the cmocka unit tests" ON)

set(VDC_SOURCES
  src/vdc_linalg.c src/vdc_status.c src/vdc_kin.c src/vdc_fsep.c src/vdc_link.c src/vdc_link_spatial.c
  src/vdc_joint.c src/vdc_inner.c src/vdc_ifc.c src/vdc_outer.c src/vdc_kf.c
  src/vdc_ref.c src/vdc_ctrl.c src/vdc_safety.c src/vdc_persist.c src/vdc_paper.c src/vdc_info.c src/vdc_fastmath.c src/vdc_params.c)

set(VDC_WARN -Wall -Wextra -Werror -Wshadow -Wconversion -Wno-sign-conversion -Wdouble-promotion -Wvla -pedantic)

# Two scalar builds: vdc_f (float, the firmware's) and vdc_d (double, the reference).
foreach(variant f d)
  add_library(vdc_${variant}_obj OBJECT ${VDC_SOURCES})
  target_include_directories(vdc_${variant}_obj PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  # no contraction into FMA: the targets are built the same way, so the float results agree bit for bit
  target_compile_options(vdc_${variant}_obj PRIVATE ${VDC_WARN} -ffp-contract=off)
  # the parameter table's units, equations and descriptions (the images keep the names only)
  target_compile_definitions(vdc_${variant}_obj PRIVATE VDC_PARAM_DOCS)
  if(variant STREQUAL "d")
    target_compile_definitions(vdc_${variant}_obj PUBLIC VDC_REAL_DOUBLE)
  endif()
  add_library(vdc_${variant} STATIC $<TARGET_OBJECTS:vdc_${variant}_obj>)
  add_library(vdc_${variant}_shared SHARED $<TARGET_OBJECTS:vdc_${variant}_obj>)
  set_target_properties(vdc_${variant}_shared PROPERTIES OUTPUT_NAME vdc_${variant})
  foreach(lib vdc_${variant} vdc_${variant}_shared)
    target_include_directories(${lib} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
    target_link_libraries(${lib} PUBLIC m)
    if(variant STREQUAL "d")
      target_compile_definitions(${lib} PUBLIC VDC_REAL_DOUBLE)
    endif()
  endforeach()
endforeach()

# The planar preset (the paper's board, 3 joints per arm, the planar VDC form only) as a float
# shared library, for the host side of the preset's checks (the parameters' layout, the agreement).
add_library(vdc_f3_shared SHARED ${VDC_SOURCES})
target_include_directories(vdc_f3_shared PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_options(vdc_f3_shared PRIVATE ${VDC_WARN} -ffp-contract=off)
target_compile_definitions(vdc_f3_shared PUBLIC VDC_PRESET_PLANAR3 PRIVATE VDC_PARAM_DOCS)
target_link_libraries(vdc_f3_shared PUBLIC m)
set_target_properties(vdc_f3_shared PROPERTIES OUTPUT_NAME vdc_f3)

if(VDC_BUILD_TESTS)
  enable_testing()
  find_library(CMOCKA_LIB cmocka REQUIRED)
  file(GLOB VDC_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/../tests/c/test_*.c)
  foreach(src ${VDC_TEST_SOURCES})
    get_filename_component(name ${src} NAME_WE)
    foreach(variant f d)
      add_executable(${name}_${variant} ${src} ${CMAKE_CURRENT_SOURCE_DIR}/../tests/c/tu.c)
      target_include_directories(${name}_${variant} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../tests/c)
      target_link_libraries(${name}_${variant} PRIVATE vdc_${variant} ${CMOCKA_LIB} m)
      target_compile_options(${name}_${variant} PRIVATE -Wall -Wextra -Werror)
      add_test(NAME ${name}_${variant} COMMAND ${name}_${variant})
    endforeach()
  endforeach()
endif()
