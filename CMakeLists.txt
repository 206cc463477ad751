cmake_minimum_required(VERSION 3.18)

# One version source: pyproject.toml (scikit-build-core passes it; plain CMake reads it).
if(DEFINED SKBUILD_PROJECT_VERSION)
  set(_ctrforce_version "${SKBUILD_PROJECT_VERSION}")
else()
  file(STRINGS "${CMAKE_CURRENT_SOURCE_DIR}/pyproject.toml" _v REGEX "^version *= *\"[^\"]+\"")
  string(REGEX REPLACE "^version *= *\"([^\"]+)\".*" "\\1" _ctrforce_version "${_v}")
endif()
project(ctrforce VERSION ${_ctrforce_version} LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

string(COMPARE EQUAL "${CMAKE_SOURCE_DIR}" "${PROJECT_SOURCE_DIR}" CTRFORCE_TOP_LEVEL)
# A plain `cmake -S . -B build` needs only Eigen, SUNDIALS, toml++ and CLI11: the Python module
# is built when pybind11 is found (always under scikit-build-core), tests and benchmarks only
# when asked for (scripts/test.sh does).
if(DEFINED SKBUILD)
  set(_python_default ON)
else()
  find_package(Python 3.9 QUIET COMPONENTS Interpreter Development.Module)
  if(Python_FOUND)
    find_package(pybind11 CONFIG QUIET)  # uses the Python found above
  endif()
  set(_python_default ${pybind11_FOUND})
endif()
option(CTRFORCE_BUILD_PYTHON "Build the Python extension ctrforce._core" ${_python_default})
option(CTRFORCE_BUILD_TESTS "Build C++ tests and register pytest with ctest (needs GTest)" OFF)
option(CTRFORCE_BUILD_BENCHMARKS "Build Google Benchmark timings (needs benchmark)" OFF)
option(CTRFORCE_WERROR "Treat warnings in ctrforce's own code as errors" ${CTRFORCE_TOP_LEVEL})
option(CTRFORCE_SANITIZE "Build with ASan + UBSan" OFF)
# Eigen vectorises its dense algebra with the instruction set it is compiled for; the default
# (x86-64 baseline: SSE2) runs on any machine. ON: this machine's (AVX2/AVX-512 with FMA), about
# twice as fast for the iekf with many points, but the binaries run only on CPUs like it.
option(CTRFORCE_NATIVE "Compile for this machine's CPU (-march=native): not portable" OFF)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(SUNDIALS 6.0 REQUIRED COMPONENTS arkode cvode nvecserial)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)

# --- header-based core library -------------------------------------------------------------
add_library(ctrforce_core INTERFACE)
add_library(ctrforce::core ALIAS ctrforce_core)
set_target_properties(ctrforce_core PROPERTIES EXPORT_NAME core)
target_include_directories(ctrforce_core INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_compile_features(ctrforce_core INTERFACE cxx_std_17)
target_link_libraries(ctrforce_core INTERFACE Eigen3::Eigen SUNDIALS::arkode SUNDIALS::cvode SUNDIALS::nvecserial
  tomlplusplus::tomlplusplus)
target_compile_definitions(ctrforce_core INTERFACE CTRFORCE_VERSION="${PROJECT_VERSION}")

add_library(ctrforce_warnings INTERFACE)
target_compile_options(ctrforce_warnings INTERFACE -Wall -Wextra -Wpedantic $<$<BOOL:${CTRFORCE_WERROR}>:-Werror>)
if(CTRFORCE_NATIVE)
  add_compile_options(-march=native)
endif()
if(CTRFORCE_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# --- command-line tool ---------------------------------------------------------------------
file(GLOB _cli_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/apps/main.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/apps/commands/*.cpp)
add_executable(ctrforce_cli ${_cli_sources})
set_target_properties(ctrforce_cli PROPERTIES OUTPUT_NAME ctrforce)
target_link_libraries(ctrforce_cli PRIVATE ctrforce_core CLI11::CLI11 ctrforce_warnings)

# --- Python extension ----------------------------------------------------------------------
if(CTRFORCE_BUILD_PYTHON)
  find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG REQUIRED)
  file(GLOB _bind_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/*.cpp)
  pybind11_add_module(_core ${_bind_sources})
  target_link_libraries(_core PRIVATE ctrforce_core)
  target_link_libraries(_core PRIVATE ctrforce_warnings)  # same strictness as the CLI and tests
  # Stage an importable package in the build tree (pure-Python files + the extension) so
  # ctest can run pytest without installing.
  set(_stage ${CMAKE_BINARY_DIR}/python/ctrforce)
  set_target_properties(_core PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${_stage})
  add_custom_target(ctrforce_python_stage ALL
    COMMAND ${CMAKE_COMMAND} -E copy_directory ${CMAKE_CURRENT_SOURCE_DIR}/python/ctrforce ${_stage}
    COMMAND ${CMAKE_COMMAND} -E copy_directory ${CMAKE_CURRENT_SOURCE_DIR}/robots ${_stage}/data/robots
    COMMAND ${CMAKE_COMMAND} -E copy_directory ${CMAKE_CURRENT_SOURCE_DIR}/scenarios ${_stage}/data/scenarios
    COMMENT "Staging the ctrforce Python package")
  add_dependencies(_core ctrforce_python_stage)
  if(DEFINED SKBUILD)
    install(TARGETS _core LIBRARY DESTINATION ctrforce)
    # Shipped robots and scenarios, for the report and notebooks (ctrforce.data_dir()).
    install(DIRECTORY robots scenarios DESTINATION ctrforce/data)
  endif()
endif()

if(DEFINED SKBUILD)
  # `pip install .` puts the CLI into the environment's bin/.
  install(TARGETS ctrforce_cli RUNTIME DESTINATION ${SKBUILD_SCRIPTS_DIR})
else()
  # C++ users: find_package(ctrforce) gives ctrforce::core (header-based) and the CLI.
  include(GNUInstallDirs)
  include(CMakePackageConfigHelpers)
  install(TARGETS ctrforce_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(DIRECTORY include/ctrforce DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(TARGETS ctrforce_core EXPORT ctrforceTargets)
  set(_cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/ctrforce)
  install(EXPORT ctrforceTargets NAMESPACE ctrforce:: DESTINATION ${_cmake_dir})
  configure_package_config_file(cmake/ctrforceConfig.cmake.in ${CMAKE_BINARY_DIR}/ctrforceConfig.cmake
    INSTALL_DESTINATION ${_cmake_dir})
  write_basic_package_version_file(${CMAKE_BINARY_DIR}/ctrforceConfigVersion.cmake COMPATIBILITY SameMinorVersion)
  install(FILES ${CMAKE_BINARY_DIR}/ctrforceConfig.cmake ${CMAKE_BINARY_DIR}/ctrforceConfigVersion.cmake
    DESTINATION ${_cmake_dir})
endif()

# --- tests ---------------------------------------------------------------------------------
if(CTRFORCE_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  file(GLOB _test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/cpp/*.cpp)
  add_executable(ctrforce_tests ${_test_sources})
  target_link_libraries(ctrforce_tests PRIVATE ctrforce_core GTest::gtest_main ctrforce_warnings)
  target_compile_definitions(ctrforce_tests PRIVATE
    CTRFORCE_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}" CTRFORCE_CLI="$<TARGET_FILE:ctrforce_cli>")
  include(GoogleTest)
  gtest_discover_tests(ctrforce_tests DISCOVERY_TIMEOUT 60)
  # The exported CMake package, used as a C++ user would: install into the build tree, then
  # configure, build and run a small consumer with find_package(ctrforce).
  if(NOT DEFINED SKBUILD)
    add_test(NAME cmake_package_consumer
      COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR} -DBUILD_DIR=${CMAKE_BINARY_DIR}
        -P ${CMAKE_CURRENT_SOURCE_DIR}/tests/cmake/run_consumer.cmake)
    set_tests_properties(cmake_package_consumer PROPERTIES TIMEOUT 600)
  endif()
  if(CTRFORCE_BUILD_PYTHON)
    add_test(NAME pytest
      COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests/python)
    set_tests_properties(pytest PROPERTIES ENVIRONMENT
      "PYTHONPATH=${CMAKE_BINARY_DIR}/python;CTRFORCE_CLI=$<TARGET_FILE:ctrforce_cli>;CTRFORCE_SOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR};MPLBACKEND=Agg")
  endif()
endif()

if(CTRFORCE_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  file(GLOB _bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/benchmarks/*.cpp)
  foreach(_src ${_bench_sources})
    get_filename_component(_name ${_src} NAME_WE)
    add_executable(${_name} ${_src})
    target_link_libraries(${_name} PRIVATE ctrforce_core benchmark::benchmark ctrforce_warnings)
    target_compile_definitions(${_name} PRIVATE CTRFORCE_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  endforeach()
endif()
