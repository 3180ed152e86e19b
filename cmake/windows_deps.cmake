# The Windows (MinGW-w64) build's third-party libraries, under the same target names the Linux
# build gets from Debian's packages, so runtime/ and apps/ link the same way on both.
# scripts/windows/build configures with CMAKE_FIND_ROOT_PATH listing the prefixes that
# scripts/windows/deps built from Debian's sources; header-only libraries come from the host's
# Debian -dev packages (source already), through a folder of links that holds only them (the
# host's /usr/include must not reach the cross compiler: it is glibc's).
set(MOTUS_HOST_HEADERS ${CMAKE_BINARY_DIR}/host-headers)
file(MAKE_DIRECTORY ${MOTUS_HOST_HEADERS})
foreach(h nlohmann CLI spdlog fmt glm stb tiny_gltf.h)
  if(NOT EXISTS /usr/include/${h})
    message(FATAL_ERROR "/usr/include/${h} missing: scripts/setup runtime installs it")
  endif()
  file(CREATE_LINK /usr/include/${h} ${MOTUS_HOST_HEADERS}/${h} SYMBOLIC)
endforeach()

function(motus_header_target name)
  add_library(${name} INTERFACE IMPORTED GLOBAL)
  set_target_properties(${name} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${ARGN}")
endfunction()
motus_header_target(nlohmann_json::nlohmann_json ${MOTUS_HOST_HEADERS})
motus_header_target(CLI11::CLI11 ${MOTUS_HOST_HEADERS})
motus_header_target(glm::glm ${MOTUS_HOST_HEADERS})
# spdlog and fmt header-only (Debian's tweakme.h selects the external fmt).
motus_header_target(spdlog::spdlog ${MOTUS_HOST_HEADERS})
set_property(TARGET spdlog::spdlog PROPERTY INTERFACE_COMPILE_DEFINITIONS FMT_HEADER_ONLY)

set(Eigen3_DIR /usr/share/eigen3/cmake CACHE PATH "Eigen's CMake package (header-only)")
find_package(Eigen3 REQUIRED NO_CMAKE_FIND_ROOT_PATH)
find_package(Threads REQUIRED)
find_package(Ceres REQUIRED)

# One imported target per compiled library: the import library from the dependency prefix.
function(motus_win_lib target header)
  cmake_parse_arguments(A "" "" "NAMES;LINK" ${ARGN})
  string(MAKE_C_IDENTIFIER "${target}" id)
  find_library(MOTUS_WIN_${id}_LIB NAMES ${A_NAMES} REQUIRED)
  find_path(MOTUS_WIN_${id}_INC ${header} REQUIRED)
  add_library(${target} UNKNOWN IMPORTED GLOBAL)
  set_target_properties(${target} PROPERTIES IMPORTED_LOCATION ${MOTUS_WIN_${id}_LIB}
    INTERFACE_INCLUDE_DIRECTORIES ${MOTUS_WIN_${id}_INC} INTERFACE_LINK_LIBRARIES "${A_LINK}")
endfunction()
motus_win_lib(PkgConfig::SNDFILE sndfile.h NAMES sndfile)
motus_win_lib(PkgConfig::SAMPLERATE samplerate.h NAMES samplerate)
motus_win_lib(fftw3 fftw3.h NAMES fftw3 fftw3-3)
motus_win_lib(PkgConfig::PORTAUDIO portaudio.h NAMES portaudio portaudio_x64 LINK winmm ole32 uuid)
motus_win_lib(PkgConfig::GLFW GLFW/glfw3.h NAMES glfw3dll glfw3 LINK opengl32 gdi32)
motus_win_lib(PkgConfig::HIDAPI hidapi/hidapi.h NAMES hidapi)
# liblo: not on Windows (runtime/vtuber/vmc_packet_win.cpp writes the OSC itself); Winsock
# for the UDP socket instead.
add_library(lo INTERFACE IMPORTED GLOBAL)
set_target_properties(lo PROPERTIES INTERFACE_LINK_LIBRARIES ws2_32)
motus_win_lib(z zlib.h NAMES z)
# fftw3f: the Linux build links it, nothing calls it.
add_library(PkgConfig::FFTW INTERFACE IMPORTED GLOBAL)

find_library(OPENBLAS_LIB NAMES openblas REQUIRED)
find_path(OPENBLAS_INCLUDE cblas.h PATH_SUFFIXES openblas REQUIRED)

# tinygltf: Debian ships it compiled for Linux only; the Windows build compiles its one
# implementation file (with stb_image) here.
file(CONFIGURE OUTPUT ${CMAKE_BINARY_DIR}/tinygltf_impl.cpp CONTENT  # rewritten only when it changes
  "#define TINYGLTF_IMPLEMENTATION\n#define STB_IMAGE_IMPLEMENTATION\n#define STB_IMAGE_WRITE_IMPLEMENTATION\n#include <tiny_gltf.h>\n")
add_library(tinygltf STATIC ${CMAKE_BINARY_DIR}/tinygltf_impl.cpp)
target_include_directories(tinygltf PUBLIC ${MOTUS_HOST_HEADERS} ${MOTUS_HOST_HEADERS}/stb)
set_target_properties(tinygltf PROPERTIES POSITION_INDEPENDENT_CODE OFF)
target_compile_options(tinygltf PRIVATE -w)  # third-party code: its warnings are not ours to fix

# No OSMesa (a hidden GLFW window stands in), no OpenCV (ffmpeg.exe writes video; PNGs go
# through stb_image_write, compiled into tinygltf above).
set(OSMESA_INCLUDE_DIRS "")
set(OpenCV_LIBS "")
set(OpenCV_INCLUDE_DIRS "")

# Windows 10 APIs; min/max macros off (they break std::min); AVX spills on a stack MinGW does
# not align to 32 bytes (GCC bug 54412): the assembler turns aligned vector moves unaligned.
add_compile_definitions(_WIN32_WINNT=0x0A00 NOMINMAX)
add_compile_options(-Wa,-muse-unaligned-vector-move)
# gnu++20: MinGW's headers hide the POSIX names (j0/j1/jn, which Ceres's jet.h calls) in strict
# ISO mode.
set(CMAKE_CXX_EXTENSIONS ON)
