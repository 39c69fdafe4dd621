cmake_minimum_required(VERSION 3.18)
project(jampack VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
# No -ffast-math: bit-reproducibility and IEEE semantics matter more than the last few percent.
set(CMAKE_CXX_FLAGS_RELEASE "-O2 -DNDEBUG")
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)

option(JAMPACK_BUILD_TESTS "Build the test suite" ON)
option(JAMPACK_BUILD_BENCH "Build the benchmarks (needs Google Benchmark)" ON)
option(JAMPACK_BUILD_PYTHON "Build the Python module (needs Python 3 with its headers and pybind11)" ON)
# AddressSanitizer + UndefinedBehaviorSanitizer build (scripts/sanitize.sh): every target
# instrumented, any finding fatal, and -Werror for the project's own code.
option(JAMPACK_SANITIZE "Build with -fsanitize=address,undefined and -Werror" OFF)
# Precompiled headers: the third-party headers nearly every translation unit includes (Eigen,
# nlohmann/json, CLI11 in apps/, GoogleTest in tests/) are parsed once per target instead of once
# per file. That saves ~1 s per file (template instantiation, not parsing, dominates: see the unity
# builds below). They change no generated code.
option(JAMPACK_PCH "Precompile the third-party headers" ON)
# Unity builds of the library and the apps: their sources compiled in batches of 8, so that the
# templates they share (Eigen, nlohmann/json, CLI11) are instantiated once per batch; a clean
# build on 2 cores spends ~3x less time on them. Every file-local name is unique in its target
# (shared helpers live in headers). No result changes: no -ffast-math, no FP contraction
# (-std=c++17), so inlining across files gives the same bits.
option(JAMPACK_UNITY "Unity builds of the library and the apps" ON)
set(JAMPACK_PCH_HEADERS <algorithm> <cmath> <functional> <memory> <sstream> <string> <vector>
    <Eigen/Dense> <Eigen/Sparse> <nlohmann/json.hpp>)
if(JAMPACK_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
  set(JAMPACK_WERROR -Werror)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    # With clang the same instrumented build also gives the libFuzzer targets (tests/fuzz).
    add_compile_options(-fsanitize=fuzzer-no-link)
    set(JAMPACK_FUZZ ON)
  endif()
endif()

include(GNUInstallDirs)

# --- dependencies (all from Debian packages; see scripts/setup.sh) ---
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(NLopt REQUIRED)
find_package(CHOLMOD REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(FFTW3 REQUIRED IMPORTED_TARGET fftw3)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)
find_package(tomlplusplus 3 REQUIRED)  # `jampack run RUN.toml` (Debian libtomlplusplus-dev)
# Spectra (header-only Lanczos eigensolver; Debian libspectra-dev): stiffness/modes.cpp only.
find_path(SPECTRA_INCLUDE_DIR Spectra/SymEigsShiftSolver.h)
if(NOT SPECTRA_INCLUDE_DIR)
  message(FATAL_ERROR "Spectra not found (Spectra/SymEigsShiftSolver.h): apt-get install libspectra-dev, see scripts/setup.sh")
endif()

# --- version header ---
execute_process(COMMAND git describe --always --dirty --tags
  WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
  OUTPUT_VARIABLE JAMPACK_GIT OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT JAMPACK_GIT)
  set(JAMPACK_GIT "unknown")
endif()
configure_file(cmake/version.h.in ${CMAKE_CURRENT_BINARY_DIR}/generated/jampack/version.h @ONLY)

# --- library: every src/<module>/*.cpp ---
file(GLOB_RECURSE JAMPACK_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(jampack_lib ${JAMPACK_SOURCES})
# The DEM and soft force loops: -O3 and no errno from sqrt (neither changes a result: no FP reassociation
# or contraction; sqrt of a negative number is still NaN).
if(NOT JAMPACK_SANITIZE)
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/dem/dem.cpp ${CMAKE_CURRENT_SOURCE_DIR}/src/soft/force_field.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/soft/minimizer.cpp
    PROPERTIES COMPILE_OPTIONS "-O3;-fno-math-errno")
endif()
if(NOT SPECTRA_INCLUDE_DIR STREQUAL "/usr/include")  # -I/usr/include would break <cmath>'s include_next
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/stiffness/modes.cpp
    PROPERTIES INCLUDE_DIRECTORIES ${SPECTRA_INCLUDE_DIR})
endif()
set_target_properties(jampack_lib PROPERTIES OUTPUT_NAME jampack)
target_include_directories(jampack_lib PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/generated>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
set_target_properties(jampack_lib PROPERTIES EXPORT_NAME jampack)
add_library(jampack::jampack ALIAS jampack_lib)
target_link_libraries(jampack_lib PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE NLopt::nlopt CHOLMOD::CHOLMOD PkgConfig::FFTW3 Threads::Threads ${CMAKE_DL_LIBS})
target_compile_options(jampack_lib PRIVATE -Wall -Wextra ${JAMPACK_WERROR})
set_target_properties(jampack_lib PROPERTIES UNITY_BUILD ${JAMPACK_UNITY})
if(JAMPACK_PCH)
  target_precompile_headers(jampack_lib PRIVATE ${JAMPACK_PCH_HEADERS})
  # (the -O3 force loops keep their own flags, so no header precompiled at -O2 goes into them)
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/dem/dem.cpp ${CMAKE_CURRENT_SOURCE_DIR}/src/soft/force_field.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/soft/minimizer.cpp PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
endif()

# --- the command-line tool: apps/*.cpp ---
# The apps' option glue and shared pieces that the Python module uses too (its keywords become
# the same library options as the command line's flags) are compiled once, into an object
# library that both link; the commands themselves (cmd_*.cpp, main.cpp) only into the binary.
set(JAMPACK_APP_SHARED analyze common soft_options dem_args dem_protocol generate compress report sweep)
list(TRANSFORM JAMPACK_APP_SHARED PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/apps/)
list(TRANSFORM JAMPACK_APP_SHARED APPEND .cpp)
add_library(jampack_apps OBJECT ${JAMPACK_APP_SHARED})
# (position-independent: the objects also go into the Python module, a shared object)
set_target_properties(jampack_apps PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_link_libraries(jampack_apps PUBLIC jampack_lib CLI11::CLI11)
target_include_directories(jampack_apps PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/apps)
target_compile_options(jampack_apps PRIVATE -Wall -Wextra ${JAMPACK_WERROR})
# `jampack report` runs scripts/report.py from the source tree (or $JAMPACK_SCRIPTS).
target_compile_definitions(jampack_apps PUBLIC JAMPACK_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
file(GLOB JAMPACK_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/apps/*.cpp)
list(REMOVE_ITEM JAMPACK_APP_SOURCES ${JAMPACK_APP_SHARED})
add_executable(jampack ${JAMPACK_APP_SOURCES})
target_link_libraries(jampack PRIVATE jampack_apps tomlplusplus::tomlplusplus)
target_compile_options(jampack PRIVATE -Wall -Wextra ${JAMPACK_WERROR})
set_target_properties(jampack_apps jampack PROPERTIES UNITY_BUILD ${JAMPACK_UNITY})
if(JAMPACK_PCH)
  # (two headers, not one reused: the objects are position-independent code, the binary's are not)
  target_precompile_headers(jampack_apps PRIVATE ${JAMPACK_PCH_HEADERS} <CLI/CLI.hpp>)
  target_precompile_headers(jampack PRIVATE ${JAMPACK_PCH_HEADERS} <CLI/CLI.hpp>)
endif()

# --- install: headers, the static library, the binary, report.py beside it, and a CMake
# package (find_package(jampack CONFIG) -> target jampack::jampack; tests/consumer uses it) ---
include(CMakePackageConfigHelpers)
install(TARGETS jampack_lib EXPORT jampackTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS jampack RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/jampack DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/generated/jampack/version.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/jampack)
# `jampack report` looks for PREFIX/share/jampack/report.py beside PREFIX/bin/jampack.
install(FILES scripts/report.py DESTINATION ${CMAKE_INSTALL_DATADIR}/jampack)
set(JAMPACK_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/jampack)
install(EXPORT jampackTargets NAMESPACE jampack:: DESTINATION ${JAMPACK_CMAKE_DIR})
configure_package_config_file(cmake/jampackConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/jampackConfig.cmake
  INSTALL_DESTINATION ${JAMPACK_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/jampackConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/jampackConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/jampackConfigVersion.cmake
  cmake/FindCHOLMOD.cmake DESTINATION ${JAMPACK_CMAKE_DIR})

# --- the Python module: python/ (pybind11; skipped with a message when not found) ---
set(JAMPACK_PYTHON OFF)
if(JAMPACK_BUILD_PYTHON AND NOT JAMPACK_SANITIZE)
  find_package(Python3 COMPONENTS Interpreter Development)
  if(Python3_FOUND)
    find_package(pybind11 CONFIG)
  endif()
  if(Python3_FOUND AND pybind11_FOUND)
    # The static library goes into the module (a shared object): position-independent code.
    set_target_properties(jampack_lib PROPERTIES POSITION_INDEPENDENT_CODE ON)
    add_subdirectory(python)
    set(JAMPACK_PYTHON ON)
    message(STATUS "jampack: Python module with ${Python3_EXECUTABLE} (pybind11 ${pybind11_VERSION})")
  else()
    message(STATUS "jampack: Python module skipped (Python 3 development files or pybind11 not found: "
                   "apt-get install python3-dev pybind11-dev; or -DJAMPACK_BUILD_PYTHON=OFF)")
  endif()
endif()

if(JAMPACK_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(JAMPACK_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
if(JAMPACK_BUILD_BENCH)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_subdirectory(bench)
  endif()
endif()
