# The wheel's build (scikit-build-core, DP_WHEEL=ON): what `make` generates into build/ for the checkout's
# build is generated here, into this build directory, with the tools of the build environment (the lcm and
# cantools wheels of pyproject.toml's build-system.requires).
find_package(Python COMPONENTS Interpreter REQUIRED)
set(_gen ${CMAKE_BINARY_DIR}/gen)
file(GLOB _lcm_types ${CMAKE_CURRENT_SOURCE_DIR}/../lcm_types/*.lcm)
execute_process(COMMAND ${Python_EXECUTABLE} -c
  "import lcm, pathlib; p = pathlib.Path(lcm.__file__).parents[1]; print(p / 'include', p / 'lib', p / 'bin' / 'lcm-gen', sep=';', end='')"
  OUTPUT_VARIABLE _lcm_paths COMMAND_ERROR_IS_FATAL ANY)
list(GET _lcm_paths 0 _lcm_inc)
list(GET _lcm_paths 1 _lcm_lib)
list(GET _lcm_paths 2 _lcm_gen)
file(REMOVE_RECURSE ${_gen})
file(MAKE_DIRECTORY ${_gen}/lcm/c ${_gen}/lcm/cpp ${_gen}/lcm/python ${_gen}/can ${_gen}/include)
execute_process(COMMAND ${_lcm_gen} --c --c-no-pubsub --c-cpath ${_gen}/lcm/c --c-hpath ${_gen}/lcm/c
  --cpp --cpp-hpath ${_gen}/lcm/cpp --python --ppath ${_gen}/lcm/python ${_lcm_types} COMMAND_ERROR_IS_FATAL ANY
  OUTPUT_QUIET)
foreach(dbc dualarm_vdc dualarm_vdc_fd)
  execute_process(COMMAND ${Python_EXECUTABLE} -m cantools generate_c_source --use-float
    ${CMAKE_CURRENT_SOURCE_DIR}/../firmware/can/${dbc}.dbc -o ${_gen}/can COMMAND_ERROR_IS_FATAL ANY OUTPUT_QUIET)
endforeach()
# the headers of the cffi bindings, preprocessed (the installed package runs no compiler)
execute_process(COMMAND ${Python_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/dualarm_vdc/core/paths.py ${_gen}/include
  COMMAND_ERROR_IS_FATAL ANY)
set(LCM_GEN_DIR ${_gen}/lcm CACHE PATH "" FORCE)
set(CAN_GEN_DIR ${_gen}/can CACHE PATH "" FORCE)
set(LCM_INCLUDE_DIR ${_lcm_inc} CACHE PATH "" FORCE)
set(LCM_LIB_DIR ${_lcm_lib} CACHE PATH "" FORCE)
