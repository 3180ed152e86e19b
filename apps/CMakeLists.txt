# The motus CLI: every apps/motus/cmd_*.cpp registers one subcommand (see cli.h), so a new
# command is a new file, not an edit here.
add_subdirectory(batch)
file(GLOB motus_cli_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/motus/*.cpp)
# Windows: the commands for users (render, live, play, devices, features, convert, complete,
# version); `bench` and `eval` are developer tools that lean on Linux (/proc, fork, Python).
if(WIN32)
  list(FILTER motus_cli_srcs EXCLUDE REGEX "/cmd_(bench|eval)[a-z_]*\\.cpp$")
endif()
# motus_cli: the CLI's own output formats, a library so that tests/cli can check them.
set(motus_cli_lib_srcs ${CMAKE_CURRENT_SOURCE_DIR}/motus/stats_json.cpp)
list(REMOVE_ITEM motus_cli_srcs ${motus_cli_lib_srcs})
add_library(motus_cli STATIC ${motus_cli_lib_srcs})
target_link_libraries(motus_cli PUBLIC motus_stream)
add_executable(motus ${motus_cli_srcs})
target_link_libraries(motus PRIVATE motus_all motus_batch motus_cli CLI11::CLI11)

# Plugin (C ABI shared library) and Python binding live in their own folders.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/plugin/CMakeLists.txt)
  add_subdirectory(plugin)
endif()
if(MOTUS_PYTHON AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/python/CMakeLists.txt)
  add_subdirectory(python)
endif()

# `cmake --install build --prefix P`: the CLI finds the model in P/share/motus/models
# (apps/motus/model_path.h), hosts link P/lib/libmotus.so with P/include/motus.h.
include(GNUInstallDirs)
if(SKBUILD)
  # The wheel: the CLI and the model inside the package, laid out as an install prefix
  # (motus/bin/motus finds motus/share/motus/models as <prefix>/bin finds <prefix>/share); the
  # `motus` console script of the wheel runs this binary (apps/python/motus/_cli.py).
  set(motus_bindir motus/bin)
  set(motus_datadir motus/share)
else()
  set(motus_bindir ${CMAKE_INSTALL_BINDIR})
  set(motus_datadir ${CMAKE_INSTALL_DATADIR})
endif()
install(TARGETS motus RUNTIME DESTINATION ${motus_bindir})
install(FILES ${CMAKE_SOURCE_DIR}/assets/models/default.safetensors ${CMAKE_SOURCE_DIR}/assets/models/MODEL_CARD.md
        DESTINATION ${motus_datadir}/motus/models)
# The shipped motion library (CC BY-NC, its attribution beside it), found as the model is.
install(FILES ${CMAKE_SOURCE_DIR}/assets/library/beat2.safetensors ${CMAKE_SOURCE_DIR}/assets/library/README.md
        DESTINATION ${motus_datadir}/motus/library)
