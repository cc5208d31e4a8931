# A user's project that consumes the controller library, built two ways (tests/cmake_consumer/check.sh):
#   VDC_CONSUME=package       find_package(dualarm_vdc) of an installed copy (CMAKE_PREFIX_PATH)
#   VDC_CONSUME=subdirectory  add_subdirectory of the checkout's firmware/ (its tests off by default)
cmake_minimum_required(VERSION 3.16)
project(vdc_consumer C)

set(VDC_CONSUME "package" CACHE STRING "package or subdirectory")
if(VDC_CONSUME STREQUAL "package")
  find_package(dualarm_vdc 0.9 REQUIRED)
elseif(VDC_CONSUME STREQUAL "subdirectory")
  add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/../../firmware dualarm_vdc)
else()
  message(FATAL_ERROR "VDC_CONSUME is ${VDC_CONSUME}: package or subdirectory")
endif()

foreach(variant f d)
  add_executable(one_cycle_${variant} one_cycle.c)
  target_link_libraries(one_cycle_${variant} PRIVATE dualarm_vdc::vdc_${variant})
endforeach()
