# libmotus: the C ABI over the streaming Pipeline (include/motus.h). Only motus_* symbols are
# exported; the static runtime libraries are linked in, so a host needs this one .so and the
# system libraries it depends on.
# Built once STREAM's Pipeline implementation is in the tree (the header alone cannot link).
file(GLOB motus_pipeline_srcs CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/runtime/stream/pipeline*.cpp)
if(NOT motus_pipeline_srcs)
  message(STATUS "libmotus: runtime/stream/pipeline*.cpp missing, plugin not built")
  return()
endif()

add_library(motus_shared SHARED motus_c.cpp motus_c_errors.cpp motus_c_log.cpp)
set_target_properties(motus_shared PROPERTIES
  OUTPUT_NAME motus
  C_VISIBILITY_PRESET hidden CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
  # 0.x: every minor version may change the ABI, so the soname carries it (libmotus.so.0.4).
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR}
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
target_compile_definitions(motus_shared PRIVATE MOTUS_BUILD_SHARED)
target_include_directories(motus_shared PUBLIC ${CMAKE_SOURCE_DIR}/include)
target_link_libraries(motus_shared PRIVATE motus_core motus_motion motus_model motus_stream motus_retrieval)
# Every symbol must resolve inside the library: a missing one is a build error, not a crash in
# the host at load time. (Not under clang's sanitizers: their runtime lives in the executable
# that loads the library, so its symbols are undefined here by design.)
if(MOTUS_SANITIZE AND CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  target_link_options(motus_shared PRIVATE -Wl,--exclude-libs,ALL)
else()
  target_link_options(motus_shared PRIVATE -Wl,--no-undefined -Wl,--exclude-libs,ALL)
endif()

# Windows: motus.dll (no "lib" prefix: what a C# DllImport("motus") and Unity look for), its
# import library libmotus.dll.a for MinGW and motus.def, from which MSVC's lib.exe makes a .lib.
if(WIN32)
  set_target_properties(motus_shared PROPERTIES PREFIX "" IMPORT_PREFIX "lib")
  target_link_options(motus_shared PRIVATE -Wl,--output-def,${CMAKE_BINARY_DIR}/lib/motus.def)
  return()  # motus_capi serves the fuzzers, which are Linux-only, and the install rules are Linux's
endif()

# The same C boundary as a static library, for programs that drive it from inside the build
# (the libFuzzer target tests/fuzz/fuzz_capi_calls.cpp, which needs its sanitizer-instrumented
# objects rather than the installed .so).
add_library(motus_capi STATIC motus_c.cpp motus_c_errors.cpp motus_c_log.cpp)
target_include_directories(motus_capi PUBLIC ${CMAKE_SOURCE_DIR}/include)
target_link_libraries(motus_capi PUBLIC motus_core motus_motion motus_model motus_stream motus_retrieval)

# `make install` (cmake --install): the library, its header and a pkg-config file, so a host
# builds with `pkg-config --cflags --libs motus` (the model goes to share/motus/models, apps/).
if(SKBUILD)  # the wheel ships the Python package, not the C library
  return()
endif()
include(GNUInstallDirs)
install(TARGETS motus_shared LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(FILES ${CMAKE_SOURCE_DIR}/include/motus.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
# Relocatable: the prefix is found from the .pc file's own place, wherever the tree is installed.
file(RELATIVE_PATH MOTUS_PC_TO_PREFIX "/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/")
string(REGEX REPLACE "/$" "" MOTUS_PC_TO_PREFIX "${MOTUS_PC_TO_PREFIX}")
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/motus.pc.in ${CMAKE_CURRENT_BINARY_DIR}/motus.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/motus.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)

