# The motus CLI: every apps/motus/cmd_*.cpp registers one subcommand (see cli.h), so a new
# command is a new file, not an edit here.
file(GLOB motus_cli_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/motus/*.cpp)
add_executable(motus ${motus_cli_srcs})
target_link_libraries(motus PRIVATE motus_all CLI11::CLI11)

# Plugin (C ABI shared library) and Python binding live in their own folders.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/plugin/CMakeLists.txt)
  add_subdirectory(plugin)
endif()
if(MOTUS_PYTHON AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/python/CMakeLists.txt)
  add_subdirectory(python)
endif()
