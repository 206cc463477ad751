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

# A wheel must run on machines without the build dependencies: SUNDIALS linked statically,
# toml++ compiled in and the C++ runtime static, so _core and the bundled CLI need nothing but
# the C library (auditwheel then names a manylinux policy). On by default under
# scikit-build-core (`pip wheel .`); a plain CMake build links the Debian shared libraries.
if(DEFINED SKBUILD)
  set(_portable_default ON)
else()
  set(_portable_default OFF)
endif()
option(CTRFORCE_PORTABLE "Link SUNDIALS, toml++ and the C++ runtime statically (wheels)" ${_portable_default})

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(SUNDIALS 6.0 REQUIRED COMPONENTS arkode cvode nvecserial)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
if(CTRFORCE_PORTABLE)
  if(NOT DEFINED SKBUILD)
    message(FATAL_ERROR "CTRFORCE_PORTABLE is for wheels (pip wheel .); the CMake package links the shared libraries")
  endif()
  set(_sundials SUNDIALS::arkode_static SUNDIALS::cvode_static SUNDIALS::nvecserial_static)
  # toml++ compiled into the core (cpp/toml/implementation.cpp) with the shared library's own
  # compile options, so every other object is the same as in a plain build (ccache shares them).
  add_library(ctrforce_toml_static INTERFACE)
  get_target_property(_toml_include tomlplusplus::tomlplusplus INTERFACE_INCLUDE_DIRECTORIES)
  get_target_property(_toml_options tomlplusplus::tomlplusplus INTERFACE_COMPILE_OPTIONS)
  target_include_directories(ctrforce_toml_static SYSTEM INTERFACE ${_toml_include})
  if(_toml_options)
    target_compile_options(ctrforce_toml_static INTERFACE ${_toml_options})
  endif()
  set(_toml ctrforce_toml_static)
  add_link_options(-static-libstdc++ -static-libgcc)
else()
  set(_sundials SUNDIALS::arkode SUNDIALS::cvode SUNDIALS::nvecserial)
  set(_toml tomlplusplus::tomlplusplus)
endif()

# The Kalman estimator's large Cholesky factorisations and inverses (solver/spd_factor.hpp) go
# to LAPACK from OpenBLAS, which chooses its kernels at run time for the CPU: binaries built for
# the x86-64 baseline then run AVX2 / AVX-512 code where the CPU has it (2x at 150 states). The
# serial flavour, linked statically with its symbols hidden: it starts no threads (the
# estimator is a per-sample loop; threads only slow 150 x 150 matrices down), shares nothing
# with another BLAS in the process (numpy's), and a wheel needs nothing more at run time.
option(CTRFORCE_LAPACK "Use OpenBLAS's LAPACK for large SPD factorisations (Debian: libopenblas-serial-dev)" ON)
if(CTRFORCE_LAPACK)
  find_library(CTRFORCE_OPENBLAS_ARCHIVE NAMES libopenblas.a
    PATHS /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/openblas-serial /usr/lib/openblas-serial NO_DEFAULT_PATH)
  if(NOT CTRFORCE_OPENBLAS_ARCHIVE)
    message(FATAL_ERROR "CTRFORCE_LAPACK: the serial OpenBLAS archive (libopenblas.a of Debian's "
      "libopenblas-serial-dev) was not found: install it (scripts/deps.sh does) or configure with "
      "-DCTRFORCE_LAPACK=OFF (Eigen only: the same results, slower with many points)")
  endif()
  get_filename_component(_openblas_name "${CTRFORCE_OPENBLAS_ARCHIVE}" NAME)
  add_library(ctrforce_lapack INTERFACE)
  target_compile_definitions(ctrforce_lapack INTERFACE CTRFORCE_HAVE_LAPACK=1)
  target_link_libraries(ctrforce_lapack INTERFACE "${CTRFORCE_OPENBLAS_ARCHIVE}" m "-Wl,--exclude-libs,${_openblas_name}")
  message(STATUS "ctrforce: LAPACK from ${CTRFORCE_OPENBLAS_ARCHIVE}")
endif()

# --- header-based core library -------------------------------------------------------------
add_library(ctrforce_core INTERFACE)
add_library(ctrforce::core ALIAS ctrforce_core)
set_target_properties(ctrforce_core PROPERTIES EXPORT_NAME core)
target_include_directories(ctrforce_core INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_compile_features(ctrforce_core INTERFACE cxx_std_17)
target_link_libraries(ctrforce_core INTERFACE Eigen3::Eigen ${_sundials} ${_toml})
if(CTRFORCE_LAPACK)
  # In-tree targets only: the installed header package stays Eigen-only (a consumer may define
  # CTRFORCE_HAVE_LAPACK and link any LAPACK).
  target_link_libraries(ctrforce_core INTERFACE $<BUILD_INTERFACE:ctrforce_lapack>)
endif()
target_compile_definitions(ctrforce_core INTERFACE CTRFORCE_VERSION="${PROJECT_VERSION}")

add_library(ctrforce_warnings INTERFACE)
target_compile_options(ctrforce_warnings INTERFACE -Wall -Wextra -Wpedantic $<$<BOOL:${CTRFORCE_WERROR}>:-Werror>)
if(CTRFORCE_NATIVE)
  add_compile_options(-march=native)
endif()
if(CTRFORCE_SANITIZE)
  # Every report is fatal (no recovery), so a test or a CLI run that triggers one fails.
  # UBSan's null and alignment checks instrument every Eigen access and double the compile
  # (estimator_kpcs.cpp 83 s -> 44 s without them); ASan reports a null dereference as a fatal
  # SEGV, and Eigen's own asserts (no NDEBUG here) check the alignment of its fixed-size objects.
  set(_sanitizers -fsanitize=address,undefined,float-cast-overflow -fno-sanitize=null,alignment
      -fno-sanitize-recover=all)
  add_compile_options(${_sanitizers} -fno-omit-frame-pointer)
  add_link_options(${_sanitizers})
endif()

# --- the compiled core (the project's own targets) --------------------------------------------
# The headers are the library (ctrforce::core above, installed as is). The CLI, the Python
# module, the tests and the benchmarks link the core compiled once instead (cpp/core/*.cpp,
# include/ctrforce/core/config.hpp): every translation unit that includes a header then compiles
# declarations only, not the whole solver stack again.
file(GLOB _compiled_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/core/*.cpp)
if(CTRFORCE_PORTABLE)
  list(APPEND _compiled_sources ${CMAKE_CURRENT_SOURCE_DIR}/cpp/toml/implementation.cpp)
endif()
add_library(ctrforce_compiled STATIC ${_compiled_sources})
target_link_libraries(ctrforce_compiled PUBLIC ctrforce_core PRIVATE $<BUILD_INTERFACE:ctrforce_warnings>)
target_compile_definitions(ctrforce_compiled PUBLIC CTRFORCE_COMPILED=1)
set_target_properties(ctrforce_compiled PROPERTIES EXPORT_NAME ctrforce OUTPUT_NAME ctrforce)
if(CTRFORCE_LAPACK)
  # Installed (ctrforce::ctrforce): its objects call LAPACK, so its users link the same archive.
  target_link_libraries(ctrforce_compiled PUBLIC
    "$<INSTALL_INTERFACE:${CTRFORCE_OPENBLAS_ARCHIVE};m;-Wl,--exclude-libs,${_openblas_name}>")
  target_compile_definitions(ctrforce_compiled PUBLIC $<INSTALL_INTERFACE:CTRFORCE_HAVE_LAPACK=1>)
endif()
# PIC for the Python module; hidden and not interposable, so calls inside a source still inline.
set_target_properties(ctrforce_compiled PROPERTIES POSITION_INDEPENDENT_CODE ON CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON)
target_compile_options(ctrforce_compiled PRIVATE -fno-semantic-interposition)

# --- command-line tool ---------------------------------------------------------------------
file(GLOB _cli_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/apps/main.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/apps/commands/*.cpp)
add_executable(ctrforce_cli ${_cli_sources})
set_target_properties(ctrforce_cli PROPERTIES OUTPUT_NAME ctrforce)
target_link_libraries(ctrforce_cli PRIVATE ctrforce_compiled CLI11::CLI11 ctrforce_warnings)
if(CTRFORCE_SANITIZE)
  # The sanitized CLI runs only the malformed-input corpus (seconds): its own sources (option
  # parsing, files) unoptimised compile a third faster; the core it links stays at -O1.
  target_compile_options(ctrforce_cli PRIVATE -O0)
endif()
# calibrate / sweep run in Python (apps/commands/python.cpp): where a build tree's CLI finds it.
if(NOT SKBUILD AND Python_EXECUTABLE)
  set_property(SOURCE ${CMAKE_CURRENT_SOURCE_DIR}/apps/commands/python.cpp APPEND PROPERTY COMPILE_DEFINITIONS
    CTRFORCE_CONFIGURED_PYTHON="${Python_EXECUTABLE}" CTRFORCE_BUILD_PYTHONPATH="${CMAKE_BINARY_DIR}/python")
endif()

# --- Python extension ----------------------------------------------------------------------
if(CTRFORCE_BUILD_PYTHON)
  find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG REQUIRED)
  file(GLOB _bind_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/*.cpp)
  pybind11_add_module(_core ${_bind_sources})
  target_link_libraries(_core PRIVATE ctrforce_compiled)
  target_link_libraries(_core PRIVATE ctrforce_warnings)  # same strictness as the CLI and tests
  # Stage an importable package in the build tree (pure-Python files + the extension) so
  # ctest can run pytest without installing.
  set(_stage ${CMAKE_BINARY_DIR}/python/ctrforce)
  set_target_properties(_core PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${_stage})
  add_custom_target(ctrforce_python_stage ALL
    COMMAND ${CMAKE_COMMAND} -E copy_directory ${CMAKE_CURRENT_SOURCE_DIR}/python/ctrforce ${_stage}
    COMMAND ${CMAKE_COMMAND} -E copy_directory ${CMAKE_CURRENT_SOURCE_DIR}/robots ${_stage}/data/robots
    COMMAND ${CMAKE_COMMAND} -E copy_directory ${CMAKE_CURRENT_SOURCE_DIR}/scenarios ${_stage}/data/scenarios
    COMMAND ${CMAKE_COMMAND} -E copy_directory ${CMAKE_CURRENT_SOURCE_DIR}/studies ${_stage}/data/studies
    COMMENT "Staging the ctrforce Python package")
  add_dependencies(_core ctrforce_python_stage)
  # Type stubs of the extension (pybind11-stubgen, when installed: scripts/requirements-dev.txt
  # and the wheel's build requirements). --exit-code fails the build on a signature or default
  # that is not valid Python (e.g. a missing __repr__), so the stubs are checked with every build.
  execute_process(COMMAND ${Python_EXECUTABLE} -c "import pybind11_stubgen" RESULT_VARIABLE _no_stubgen
    OUTPUT_QUIET ERROR_QUIET)
  if(_no_stubgen EQUAL 0)
    set(_stubs_default ON)
  else()
    set(_stubs_default OFF)
  endif()
  option(CTRFORCE_STUBS "Generate ctrforce/_core/*.pyi with pybind11-stubgen" ${_stubs_default})
  if(CTRFORCE_STUBS)
    add_custom_command(TARGET _core POST_BUILD
      COMMAND ${CMAKE_COMMAND} -E rm -rf ${CMAKE_BINARY_DIR}/stubs
      COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${CMAKE_BINARY_DIR}/python
        ${Python_EXECUTABLE} -m pybind11_stubgen ctrforce._core --exit-code -o ${CMAKE_BINARY_DIR}/stubs
        --enum-class-locations=ShapeModelKind:ctrforce._core
      COMMAND ${CMAKE_COMMAND} -E copy_directory ${CMAKE_BINARY_DIR}/stubs/ctrforce ${_stage}
      COMMENT "Generating the type stubs of ctrforce._core (pybind11-stubgen)" VERBATIM)
  endif()
  if(DEFINED SKBUILD)
    install(TARGETS _core LIBRARY DESTINATION ctrforce)
    if(CTRFORCE_STUBS)
      install(DIRECTORY ${CMAKE_BINARY_DIR}/stubs/ctrforce/ DESTINATION ctrforce)
    endif()
    # Shipped robots, scenarios and study specs, for the report and notebooks (ctrforce.data_dir()).
    install(DIRECTORY robots scenarios studies DESTINATION ctrforce/data)
  endif()
endif()

if(DEFINED SKBUILD)
  # `pip install .` puts the CLI into the environment's bin/.
  install(TARGETS ctrforce_cli RUNTIME DESTINATION ${SKBUILD_SCRIPTS_DIR})
else()
  # C++ users: find_package(ctrforce) gives ctrforce::ctrforce (the compiled core: fast builds),
  # ctrforce::core (header-only: every definition inline) and the CLI.
  include(GNUInstallDirs)
  include(CMakePackageConfigHelpers)
  install(TARGETS ctrforce_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(DIRECTORY include/ctrforce DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(TARGETS ctrforce_core ctrforce_compiled EXPORT ctrforceTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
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
  # The sanitizer job and the wheel check have build trees of their own: scripts/test.sh --full
  # runs them (scripts/sanitize.sh, scripts/wheel_check.sh).
  find_package(GTest REQUIRED)
  file(GLOB _test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/cpp/*.cpp)
  add_executable(ctrforce_tests ${_test_sources})
  target_link_libraries(ctrforce_tests PRIVATE ctrforce_compiled GTest::gtest_main ctrforce_warnings)
  if(CTRFORCE_SANITIZE)
    # The sanitizer tree (CI) compiles the test sources in two unity batches: each batch parses
    # the headers and instantiates Eigen once, half the compile of one file each. Only there:
    # in the Release tree a one-file change would recompile its whole batch. The anonymous
    # namespaces of the batched files then sit in one file, which GCC warns about.
    set_target_properties(ctrforce_tests PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 9)
    target_compile_options(ctrforce_tests PRIVATE -Wno-subobject-linkage)
  endif()
  target_compile_definitions(ctrforce_tests PRIVATE
    CTRFORCE_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}" CTRFORCE_CLI="$<TARGET_FILE:ctrforce_cli>")
  include(GoogleTest)
  gtest_discover_tests(ctrforce_tests DISCOVERY_TIMEOUT 60)
  # The exported CMake package, used as a C++ user would: install into the build tree, then
  # configure, build and run a small consumer with find_package(ctrforce).
  if(NOT DEFINED SKBUILD)
    # ctrforce::ctrforce in every tier; ctrforce::core (header-only: one translation unit holds the
    # whole solver stack, 4 min and 3 GB to compile) labelled `full`: scripts/test.sh --full runs it.
    foreach(_target ctrforce core)
      add_test(NAME cmake_package_consumer_${_target}
        COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR} -DBUILD_DIR=${CMAKE_BINARY_DIR}
          -DTARGET=${_target} -P ${CMAKE_CURRENT_SOURCE_DIR}/tests/cmake/run_consumer.cmake)
      set_tests_properties(cmake_package_consumer_${_target} PROPERTIES TIMEOUT 900 COST 500)
    endforeach()
    set_tests_properties(cmake_package_consumer_core PROPERTIES LABELS full COST 2000)
  endif()
  if(CTRFORCE_BUILD_PYTHON)
    # The Python tests on every core (pytest-xdist; a test file's tests stay in one worker, so
    # its module-scoped fixtures are made once). COST: ctest starts the longest tests first.
    add_test(NAME pytest
      COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider -n auto --dist loadfile
              ${CMAKE_CURRENT_SOURCE_DIR}/tests/python)
    set_tests_properties(pytest PROPERTIES COST 1000 ENVIRONMENT
      "PYTHONPATH=${CMAKE_BINARY_DIR}/python;CTRFORCE_CLI=$<TARGET_FILE:ctrforce_cli>;CTRFORCE_SOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR};MPLBACKEND=Agg;CTRFORCE_TEST_SUMMARY=${CMAKE_BINARY_DIR}/pytest-summary.txt")
  endif()
endif()

if(CTRFORCE_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  file(GLOB _bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/benchmarks/*.cpp)
  foreach(_src ${_bench_sources})
    get_filename_component(_name ${_src} NAME_WE)
    add_executable(${_name} ${_src})
    target_link_libraries(${_name} PRIVATE ctrforce_compiled benchmark::benchmark ctrforce_warnings)
    target_compile_definitions(${_name} PRIVATE CTRFORCE_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  endforeach()
endif()
