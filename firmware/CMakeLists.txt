cmake_minimum_required(VERSION 3.16)
# the version is written once, in the header (vdc_version.h)
file(STRINGS ${CMAKE_CURRENT_LIST_DIR}/include/vdc/vdc_version.h _vdc_version_line REGEX "#define VDC_VERSION_STRING")
string(REGEX REPLACE ".*\"([0-9]+\\.[0-9]+\\.[0-9]+)\".*" "\\1" VDC_VERSION "${_vdc_version_line}")
project(dualarm_vdc VERSION ${VDC_VERSION} DESCRIPTION "Dual-arm virtual decomposition control with adaptive variable impedance" LANGUAGES C)

set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)

# A cross build for a microcontroller (CMAKE_SYSTEM_NAME Generic, cmake/arm-none-eabi.cmake) has static
# libraries only, keeps the parameter table's names only and builds no tests.
if(CMAKE_SYSTEM_NAME STREQUAL "Generic")
  set(_vdc_hosted OFF)
else()
  set(_vdc_hosted ON)
endif()
# The tests need cmocka and the checkout's tests/c: on by default only when this is the top-level project
# and not a cross build (a user's add_subdirectory gets the library alone; the host build turns them on itself).
if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  set(_vdc_top ON)
else()
  set(_vdc_top OFF)
endif()
if(_vdc_top AND _vdc_hosted)
  set(_vdc_tests ON)
else()
  set(_vdc_tests OFF)
endif()
option(VDC_BUILD_TESTS "Build the cmocka unit tests (needs cmocka and ../tests/c)" ${_vdc_tests})
option(VDC_BUILD_SHARED "Also build the shared libraries (the host side's Python binding loads them)" ${_vdc_hosted})
option(VDC_PARAM_DOCS "Keep the parameter table's units, equations and descriptions in the library" ${_vdc_hosted})
option(VDC_INSTALL "Install the library, its headers, its CMake package and pkg-config files" ${_vdc_top})
if(_vdc_hosted)
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
endif()

set(VDC_SOURCES
  src/vdc_linalg.c src/vdc_status.c src/vdc_kin.c src/vdc_fsep.c src/vdc_link.c src/vdc_link_spatial.c
  src/vdc_joint.c src/vdc_inner.c src/vdc_ifc.c src/vdc_outer.c src/vdc_kf.c
  src/vdc_ref.c src/vdc_ctrl.c src/vdc_safety.c src/vdc_persist.c src/vdc_paper.c src/vdc_info.c src/vdc_fastmath.c src/vdc_params.c src/vdc_q.c)

set(VDC_WARN -Wall -Wextra -Werror -Wshadow -Wconversion -Wno-sign-conversion -Wdouble-promotion -Wvla -pedantic)

# Two scalar builds: vdc_f (float, the firmware's) and vdc_d (double, the reference), each as
# dualarm_vdc::vdc_f / dualarm_vdc::vdc_d to a user (installed or add_subdirectory).
include(GNUInstallDirs)
set(_vdc_include $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
set(VDC_INSTALL_TARGETS)
foreach(variant f d)
  add_library(vdc_${variant}_obj OBJECT ${VDC_SOURCES})
  target_include_directories(vdc_${variant}_obj PUBLIC ${_vdc_include})
  # no contraction into FMA: the targets are built the same way, so the float results agree bit for bit
  target_compile_options(vdc_${variant}_obj PRIVATE ${VDC_WARN} -ffp-contract=off)
  if(VDC_PARAM_DOCS)
    # the parameter table's units, equations and descriptions (the images keep the names only)
    target_compile_definitions(vdc_${variant}_obj PRIVATE VDC_PARAM_DOCS)
  endif()
  if(variant STREQUAL "d")
    target_compile_definitions(vdc_${variant}_obj PUBLIC VDC_REAL_DOUBLE)
  endif()
  set(_libs vdc_${variant})
  add_library(vdc_${variant} STATIC $<TARGET_OBJECTS:vdc_${variant}_obj>)
  if(VDC_BUILD_SHARED)
    add_library(vdc_${variant}_shared SHARED $<TARGET_OBJECTS:vdc_${variant}_obj>)
    set_target_properties(vdc_${variant}_shared PROPERTIES OUTPUT_NAME vdc_${variant})
    list(APPEND _libs vdc_${variant}_shared)
  endif()
  foreach(lib ${_libs})
    target_include_directories(${lib} PUBLIC ${_vdc_include})
    target_link_libraries(${lib} PUBLIC m)
    if(variant STREQUAL "d")
      target_compile_definitions(${lib} PUBLIC VDC_REAL_DOUBLE)
    endif()
    add_library(dualarm_vdc::${lib} ALIAS ${lib})
  endforeach()
  list(APPEND VDC_INSTALL_TARGETS ${_libs})
endforeach()

if(VDC_BUILD_SHARED)
  # The planar preset (the paper's board, 3 joints per arm, the planar VDC form only) as a float
  # shared library, for the host side of the preset's checks (the parameters' layout, the agreement).
  add_library(vdc_f3_shared SHARED ${VDC_SOURCES})
  target_include_directories(vdc_f3_shared PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_compile_options(vdc_f3_shared PRIVATE ${VDC_WARN} -ffp-contract=off)
  target_compile_definitions(vdc_f3_shared PUBLIC VDC_PRESET_PLANAR3 PRIVATE VDC_PARAM_DOCS)
  target_link_libraries(vdc_f3_shared PUBLIC m)
  set_target_properties(vdc_f3_shared PROPERTIES OUTPUT_NAME vdc_f3)
endif()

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

# The package: the static (and shared) libraries, the public headers, dualarm_vdcConfig.cmake with its
# version file and the exported targets (namespace dualarm_vdc::), and a pkg-config file per scalar.
if(VDC_INSTALL)
  include(CMakePackageConfigHelpers)
  set(VDC_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/dualarm_vdc)
  install(TARGETS ${VDC_INSTALL_TARGETS} EXPORT dualarm_vdcTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
          RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(DIRECTORY include/vdc DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.h")
  install(EXPORT dualarm_vdcTargets NAMESPACE dualarm_vdc:: DESTINATION ${VDC_CMAKE_DIR})
  configure_package_config_file(cmake/dualarm_vdcConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/dualarm_vdcConfig.cmake
                                INSTALL_DESTINATION ${VDC_CMAKE_DIR})
  write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/dualarm_vdcConfigVersion.cmake
                                   VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/dualarm_vdcConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/dualarm_vdcConfigVersion.cmake
          DESTINATION ${VDC_CMAKE_DIR})
  foreach(variant f d)
    if(variant STREQUAL "d")
      set(VDC_PC_SCALAR "double")
      set(VDC_PC_CFLAGS "-DVDC_REAL_DOUBLE")
    else()
      set(VDC_PC_SCALAR "float")
      set(VDC_PC_CFLAGS "")
    endif()
    set(VDC_PC_LIB vdc_${variant})
    configure_file(cmake/dualarm_vdc.pc.in ${CMAKE_CURRENT_BINARY_DIR}/dualarm_vdc_${variant}.pc @ONLY)
    install(FILES ${CMAKE_CURRENT_BINARY_DIR}/dualarm_vdc_${variant}.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
  endforeach()
endif()
