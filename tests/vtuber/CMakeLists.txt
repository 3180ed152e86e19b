# VTuber tests: the GoogleTest binary (VMC on loopback, HID report parsing, retargeting) and
# the C program that drives libmotus through include/motus.h only.
file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER srcs EXCLUDE REGEX "/plugin_[a-z_]+\\.cpp$")  # hosts of libmotus, below
add_executable(test_vtuber ${srcs})
# vtuber, and render for the VRM avatars retargeting is tested through.
target_link_libraries(test_vtuber PRIVATE motus_vtuber motus_render GTest::gtest GTest::gtest_main)
target_compile_definitions(test_vtuber PRIVATE MOTUS_TEST_DATA="${CMAKE_SOURCE_DIR}/tests/data"
  MOTUS_VTUBER_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data")
gtest_discover_tests(test_vtuber DISCOVERY_MODE PRE_TEST
  WORKING_DIRECTORY ${CMAKE_SOURCE_DIR} PROPERTIES LABELS vtuber TIMEOUT 600)

if(TARGET motus_shared AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/plugin_c_api.c)
  add_executable(test_plugin_c ${CMAKE_CURRENT_SOURCE_DIR}/plugin_c_api.c)
  set_target_properties(test_plugin_c PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON)
  target_link_libraries(test_plugin_c PRIVATE motus_shared Threads::Threads m)
  add_test(NAME plugin.c_api COMMAND test_plugin_c ${CMAKE_SOURCE_DIR}
    WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
  set_tests_properties(plugin.c_api PROPERTIES LABELS vtuber TIMEOUT 600)
  add_executable(test_plugin_c_robustness ${CMAKE_CURRENT_SOURCE_DIR}/plugin_c_robustness.c)
  set_target_properties(test_plugin_c_robustness PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON)
  target_link_libraries(test_plugin_c_robustness PRIVATE motus_shared m)
  # Under clang's sanitizers the C++ parts of their runtime (which the library's C++ needs) come
  # only with the C++ driver; the programs stay C.
  if(MOTUS_SANITIZE AND CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    set_target_properties(test_plugin_c test_plugin_c_robustness PROPERTIES LINKER_LANGUAGE CXX)
  endif()
  add_test(NAME plugin.c_robustness COMMAND test_plugin_c_robustness ${CMAKE_SOURCE_DIR}
    WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
  set_tests_properties(plugin.c_robustness PROPERTIES LABELS vtuber TIMEOUT 600)
  # A C++ host with spdlog of its own: libmotus leaves its default logger alone.
  add_executable(test_plugin_spdlog_host ${CMAKE_CURRENT_SOURCE_DIR}/plugin_spdlog_host.cpp)
  target_link_libraries(test_plugin_spdlog_host PRIVATE motus_shared spdlog::spdlog)
  add_test(NAME plugin.spdlog_host COMMAND test_plugin_spdlog_host ${CMAKE_SOURCE_DIR}
    WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
  set_tests_properties(plugin.spdlog_host PROPERTIES LABELS vtuber TIMEOUT 600)
endif()
