cmake_minimum_required(VERSION 3.20)
project(slung VERSION 0.2.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SLUNG_BUILD_TESTS "Build the test suite" ON)
option(SLUNG_BUILD_BENCH "Build the Google Benchmark suite" OFF)
option(SLUNG_SANITIZE "Build with ASan and UBSan" OFF)
option(SLUNG_NATIVE "Tune for the build machine (-march=native)" OFF)
option(SLUNG_WITH_MPI "Build the MPI executor (mpirun/srun slung run) when MPI is found" ON)
option(SLUNG_FUZZ "Build only the libFuzzer target of the spec and scenario readers (clang; tests/fuzz)" OFF)
option(SLUNG_BUILD_PYTHON "Build the Python module (python/) when pybind11 is found" ON)

if(SLUNG_FUZZ)  # a build of its own: no HDF5, OpenMP or tests, and every object instrumented
  enable_testing()
  add_subdirectory(tests/fuzz)
  return()
endif()

include(GNUInstallDirs)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Boost 1.71 REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(HDF5 REQUIRED COMPONENTS C CXX HL)
find_package(nlohmann_json 3.9 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
find_package(ZLIB REQUIRED)  # crc32 of checkpoint records and files (zlib1g-dev, also HDF5's deflate)
# slung tune: NLopt's C library through its C++ header nlopt.hpp (libnlopt-cxx-dev, which pulls in
# libnlopt-dev). Debian ships two configs named NLopt (nlopt, nlopt_cxx): whichever is found, link
# its library, one only (each is a whole NLopt).
find_package(NLopt 2.6 REQUIRED CONFIG)
find_path(SLUNG_NLOPT_HPP nlopt.hpp REQUIRED HINTS ${NLOPT_INCLUDE_DIRS})
if(TARGET NLopt::nlopt_cxx)
  set(SLUNG_NLOPT NLopt::nlopt_cxx)
else()
  set(SLUNG_NLOPT NLopt::nlopt)
endif()
find_package(PkgConfig REQUIRED)
pkg_check_modules(SLEEF REQUIRED IMPORTED_TARGET sleef)  # vectorised exp, sincos (libsleef-dev)
set(SLUNG_HAVE_MPI OFF)
if(SLUNG_WITH_MPI)
  find_package(MPI COMPONENTS CXX)  # libopenmpi-dev
  if(MPI_CXX_FOUND)
    set(SLUNG_HAVE_MPI ON)
  else()
    message(STATUS "MPI not found: building without the MPI executor")
  endif()
endif()

# Flags live on interface targets, not in global state.
add_library(slung_options INTERFACE)
target_compile_features(slung_options INTERFACE cxx_std_17)
add_library(slung_warnings INTERFACE)
target_compile_options(slung_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wno-unused-parameter)
# The libraries are position-independent (the Python module links them): without this, GCC treats
# every exported function as interposable and inlines no call to it, not even within its own file.
# This build's only: an installed slung does not hand the flag to its consumers.
target_compile_options(slung_options INTERFACE
  $<BUILD_INTERFACE:$<$<CXX_COMPILER_ID:GNU,Clang>:-fno-semantic-interposition>>)
if(SLUNG_SANITIZE)
  target_compile_options(slung_options INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer)
  target_link_options(slung_options INTERFACE -fsanitize=address,undefined)
endif()
if(SLUNG_NATIVE)
  # No contraction into FMA: the stage sums (vmath.cpp) must keep odeint's
  # separate multiplies and adds, and results stay those of a generic build
  # wherever libm and the run-time kernels agree.
  target_compile_options(slung_options INTERFACE -march=native -ffp-contract=off)
endif()

# HDF5's CMake find module gives variables; wrap them in one target
# (slungConfig.cmake builds the same one from the consumer's HDF5).
include(cmake/SlungHdf5.cmake)
slung_hdf5_target(slung_hdf5)

# Version and git sha, written into every output file.
include(cmake/GitSha.cmake)
configure_file(cmake/version.hpp.in ${CMAKE_BINARY_DIR}/generated/slung/version.hpp @ONLY)
# The default sweep, compiled in so that `slung run` with no spec works from any directory.
file(READ ${CMAKE_SOURCE_DIR}/sweeps/default.json SLUNG_DEFAULT_SPEC)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/sweeps/default.json)
configure_file(cmake/default_spec.hpp.in ${CMAKE_BINARY_DIR}/generated/slung/default_spec.hpp @ONLY)

# One library per module, so a module can be built and tested on its own.
function(slung_module name dir)
  file(GLOB_RECURSE srcs CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/${dir}/*.cpp)
  add_library(${name} STATIC ${srcs})
  target_include_directories(${name} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}/include>
    $<BUILD_INTERFACE:${CMAKE_BINARY_DIR}/generated>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(${name} PUBLIC slung_options PRIVATE $<BUILD_INTERFACE:slung_warnings>)
  set_target_properties(${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
endfunction()

slung_module(slung_scenario scenario)
target_link_libraries(slung_scenario PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json)

slung_module(slung_dynamics dynamics)
target_link_libraries(slung_dynamics PUBLIC slung_scenario Eigen3::Eigen PRIVATE PkgConfig::SLEEF Boost::headers)
# The stage sums must stay one multiply and one add per term on every path (vmath.hpp);
# GCC contracts them to FMA wherever the target has it (avx512f does, aarch64 always) unless told not to.
set_source_files_properties(${CMAKE_SOURCE_DIR}/src/dynamics/vmath.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")
# The AVX2 kernels (SLEEF's exp, sincos) are called only after a run-time CPU check (vmath.hpp),
# so the rest of the build stays generic x86-64.
string(TOLOWER "${CMAKE_SYSTEM_PROCESSOR}" slung_cpu)
if(slung_cpu MATCHES "^(x86_64|amd64)$")
  set_source_files_properties(${CMAKE_SOURCE_DIR}/src/dynamics/simd_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma")
  set_source_files_properties(${CMAKE_SOURCE_DIR}/src/dynamics/simd_avx512.cpp PROPERTIES COMPILE_OPTIONS "-mavx512f;-mfma")
  target_compile_definitions(slung_dynamics PRIVATE SLUNG_HAVE_AVX2=1)  # the one switch the sources test
else()
  set_source_files_properties(${CMAKE_SOURCE_DIR}/src/dynamics/simd_avx2.cpp ${CMAKE_SOURCE_DIR}/src/dynamics/simd_avx512.cpp
                              PROPERTIES HEADER_FILE_ONLY ON)
endif()

slung_module(slung_sim sim)
target_link_libraries(slung_sim PUBLIC slung_dynamics Boost::headers)

slung_module(slung_io io)
target_link_libraries(slung_io PUBLIC slung_sim $<BUILD_INTERFACE:slung_hdf5> $<INSTALL_INTERFACE:slung::hdf5>
                              PRIVATE OpenMP::OpenMP_CXX ZLIB::ZLIB)

slung_module(slung_sweep sweep)
target_link_libraries(slung_sweep PUBLIC slung_io OpenMP::OpenMP_CXX Boost::headers Threads::Threads PRIVATE ZLIB::ZLIB)

slung_module(slung_tune tune)
target_link_libraries(slung_tune PUBLIC slung_sweep PRIVATE ${SLUNG_NLOPT})

slung_module(slung_boundary boundary)
target_link_libraries(slung_boundary PUBLIC slung_sweep)

# Subset simulation (Au & Beck 2001) for rare failure probabilities: the estimator and the `subset` block.
slung_module(slung_subset subset)
target_link_libraries(slung_subset PUBLIC slung_sweep PRIVATE Boost::headers)

if(SLUNG_HAVE_MPI)
  slung_module(slung_mpi mpi)
  target_link_libraries(slung_mpi PUBLIC slung_sweep MPI::MPI_CXX)
  target_compile_definitions(slung_mpi PUBLIC SLUNG_HAVE_MPI=1)
endif()

file(GLOB cli_srcs CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/cli/*.cpp)
add_executable(slung ${cli_srcs})
target_link_libraries(slung PRIVATE slung_sweep slung_tune slung_boundary slung_subset CLI11::CLI11 slung_warnings $<$<BOOL:${SLUNG_HAVE_MPI}>:slung_mpi>)
# analysis/ of an installed slung, relative to its bin/; in the build tree a
# file next to the binary names the source tree's (neither is compiled in).
file(RELATIVE_PATH SLUNG_ANALYSIS_FROM_BIN ${CMAKE_INSTALL_FULL_BINDIR}
     ${CMAKE_INSTALL_FULL_DATADIR}/slung/analysis)
target_compile_definitions(slung PRIVATE SLUNG_ANALYSIS_FROM_BIN="${SLUNG_ANALYSIS_FROM_BIN}")
file(GENERATE OUTPUT $<TARGET_FILE_DIR:slung>/slung-analysis-dir CONTENT "${CMAKE_SOURCE_DIR}/analysis\n")

include(cmake/SlungPython.cmake)

include(cmake/SlungInstall.cmake)
if(SLUNG_HAVE_PYTHON_MODULE)
  add_subdirectory(python)
endif()

if(SLUNG_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SLUNG_BUILD_BENCH)
  add_subdirectory(bench)
endif()
