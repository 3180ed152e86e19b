cmake_minimum_required(VERSION 3.22)
project(motus VERSION 0.5.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

# ccache, when installed, makes a second tree of the same sources (the wheel's build/wheel beside
# build/) cost a cache lookup per file instead of a compile.
find_program(MOTUS_CCACHE ccache)
if(MOTUS_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_C_COMPILER_LAUNCHER ${MOTUS_CCACHE})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${MOTUS_CCACHE})
endif()

option(MOTUS_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(MOTUS_FUZZ "Build libFuzzer targets (needs clang)" OFF)
option(MOTUS_TESTS "Build the tests" ON)
option(MOTUS_BENCH "Build Google Benchmark targets" ON)
option(MOTUS_PYTHON "Build the pybind11 feature binding" ON)

# Instruction sets are chosen at run time: never -march=native. Kernels that need AVX2/AVX-512
# compile those functions with target attributes and dispatch on cpuid.
add_compile_options(-Wall -Wextra -Wno-unused-parameter)
if(MOTUS_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

# Windows (cross-built with MinGW-w64 by `make windows`): the same libraries built from Debian's
# sources, under the same target names (cmake/windows_deps.cmake).
if(WIN32)
  include(cmake/windows_deps.cmake)
else()
# Third-party libraries: Debian packages only (scripts/setup installs them).
find_package(PkgConfig REQUIRED)
find_package(Threads REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(glm REQUIRED)
find_package(Eigen3 REQUIRED)
pkg_check_modules(SNDFILE REQUIRED IMPORTED_TARGET sndfile)
pkg_check_modules(SAMPLERATE REQUIRED IMPORTED_TARGET samplerate)
pkg_check_modules(FFTW REQUIRED IMPORTED_TARGET fftw3f)
pkg_check_modules(PORTAUDIO REQUIRED IMPORTED_TARGET portaudio-2.0)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
pkg_check_modules(GLFW REQUIRED IMPORTED_TARGET glfw3)
pkg_check_modules(HIDAPI REQUIRED IMPORTED_TARGET hidapi-hidraw)
find_package(OpenGL REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio)
find_package(Ceres REQUIRED)
# OpenBLAS: the one Debian's alternatives select (libopenblas.so.0 and libblas.so.3, which OpenCV
# and Ceres pull in, must be the same build, or the loader mixes two OpenBLAS copies in one process).
# motus drives its own threads: the engine calls openblas_set_num_threads(1) at start-up, which makes
# the pthread build behave as the serial one.
find_library(OPENBLAS_LIB NAMES openblas REQUIRED)
find_path(OPENBLAS_INCLUDE cblas.h PATH_SUFFIXES openblas REQUIRED)
endif()

set(MOTUS_ROOT ${CMAKE_SOURCE_DIR})
add_compile_definitions(MOTUS_SOURCE_DIR="${CMAKE_SOURCE_DIR}" MOTUS_VERSION="${PROJECT_VERSION}")

include_directories(${CMAKE_SOURCE_DIR} ${CMAKE_SOURCE_DIR}/include)

add_subdirectory(runtime)
add_subdirectory(apps)
if(MOTUS_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
