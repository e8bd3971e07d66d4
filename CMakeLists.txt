# The compiled rollout (src/kernel.cpp -> the module _dcji_pin_kernel), built by
# scikit-build-core at `pip install .`, against the C++ headers that the `pin` wheel ships
# (Pinocchio, with Eigen from cmeel-eigen and Boost from cmeel-boost; header-only use, so the
# module links no Pinocchio library). The package's Python files and its robot files
# (urdf/ -> dcji_pin/urdf, models/ -> dcji_pin/models) are installed here too.
cmake_minimum_required(VERSION 3.18...3.31)
project(dcji_pin_kernel LANGUAGES NONE)

option(DCJI_PIN_BUILD_KERNEL "Build the compiled rollout (else the wheel is Python only)" ON)

install(DIRECTORY urdf/ DESTINATION dcji_pin/urdf)
install(DIRECTORY models/ DESTINATION dcji_pin/models FILES_MATCHING PATTERN "*.toml")

if(NOT DCJI_PIN_BUILD_KERNEL)
  return()
endif()

# Without a C++ compiler or Python's headers the package installs without the kernel: the
# rollout then runs in Python (dcji_pin.kernel says so in one line).
include(CheckLanguage)
check_language(CXX)
if(NOT CMAKE_CXX_COMPILER)
  message(WARNING "dcji-pin: no C++ compiler found, installing without the compiled kernel "
                  "(install g++ and reinstall for the fast rollout)")
  return()
endif()
enable_language(CXX)
find_package(Python 3.10 COMPONENTS Interpreter Development.Module)
if(NOT Python_Development.Module_FOUND)
  message(WARNING "dcji-pin: Python's C headers (Python.h) not found, installing without the "
                  "compiled kernel (install python3-dev and reinstall for the fast rollout)")
  return()
endif()
execute_process(
  COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE nanobind_ROOT COMMAND_ERROR_IS_FATAL ANY)
find_package(nanobind CONFIG REQUIRED)

# the cmeel prefix of the build environment: the folder of sys.path that holds Pinocchio's headers
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c
    "import sys, pathlib; print(next(str(p / 'cmeel.prefix') for p in map(pathlib.Path, sys.path) if (p / 'cmeel.prefix' / 'include' / 'pinocchio' / 'config.hpp').is_file()))"
  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE CMEEL_PREFIX RESULT_VARIABLE found)
if(NOT found EQUAL 0 OR NOT EXISTS "${CMEEL_PREFIX}/include/eigen3/Eigen/Core")
  message(FATAL_ERROR "Pinocchio's and Eigen's headers were not found (the `pin` and "
                      "`cmeel-eigen` wheels, build requirements in pyproject.toml)")
endif()
message(STATUS "dcji-pin kernel: Pinocchio and Eigen headers from ${CMEEL_PREFIX}")

nanobind_add_module(_dcji_pin_kernel NB_STATIC NOMINSIZE src/kernel.cpp)
target_include_directories(_dcji_pin_kernel SYSTEM PRIVATE
  "${CMEEL_PREFIX}/include" "${CMEEL_PREFIX}/include/eigen3")
target_compile_features(_dcji_pin_kernel PRIVATE cxx_std_17)
target_compile_definitions(_dcji_pin_kernel PRIVATE BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS
  BOOST_MPL_LIMIT_LIST_SIZE=30 BOOST_MPL_LIMIT_VECTOR_SIZE=30
  BOOST_FUSION_INVOKE_MAX_ARITY=12)
install(TARGETS _dcji_pin_kernel LIBRARY DESTINATION .)
