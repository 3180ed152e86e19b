# One GoogleTest executable per runtime module, built from tests/<module>/*.cpp.
# A module folder with its own CMakeLists.txt (extra programs, fixtures) is added instead.
# `make demo` installs only the runtime's packages: without GoogleTest the tests are left out.
find_package(GTest)
if(NOT GTest_FOUND)
  message(STATUS "GoogleTest not found: tests skipped (make test installs it)")
  return()
endif()
include(GoogleTest)

function(motus_test_module mod)
  set(dir ${CMAKE_CURRENT_SOURCE_DIR}/${mod})
  if(EXISTS ${dir}/CMakeLists.txt)
    add_subdirectory(${mod})
    return()
  endif()
  file(GLOB srcs CONFIGURE_DEPENDS ${dir}/*.cpp)
  if(NOT srcs)
    return()
  endif()
  add_executable(test_${mod} ${srcs})
  # Only the module under test (its own dependencies come with it): a test that reaches into a
  # module its module does not build on fails to link, so the layering is enforced here.
  target_link_libraries(test_${mod} PRIVATE motus_${mod} GTest::gtest GTest::gtest_main)
  target_compile_definitions(test_${mod} PRIVATE MOTUS_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data")
  gtest_discover_tests(test_${mod} DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 120
    WORKING_DIRECTORY ${CMAKE_SOURCE_DIR} PROPERTIES LABELS ${mod} TIMEOUT 600)
endfunction()

foreach(mod core stream motion model complete render vtuber batch retrieval)
  motus_test_module(${mod})
endforeach()

# Each kernel path forced with MOTUS_ISA (runtime/model/cpu_features.h), against double-precision
# references; a path this CPU lacks reports Skipped, by name ("not available on this CPU"). The
# generic run caps OpenBLAS too (its own cpuid pick, at load): Nehalem has no AVX.
if(TARGET test_model)
  foreach(isa generic avx2 avx512)
    set(env MOTUS_ISA=${isa})
    if(isa STREQUAL "generic")
      list(APPEND env OPENBLAS_CORETYPE=Nehalem)
    endif()
    add_test(NAME ops_isa.${isa} COMMAND test_model --gtest_filter=OpsIsa.* WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
    set_tests_properties(ops_isa.${isa} PROPERTIES ENVIRONMENT "${env}" LABELS model TIMEOUT 600
      SKIP_REGULAR_EXPRESSION "not available on this CPU")
  endforeach()
endif()

if(MOTUS_FUZZ AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/CMakeLists.txt)
  add_subdirectory(fuzz)
endif()
if(MOTUS_BENCH AND EXISTS ${CMAKE_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(${CMAKE_SOURCE_DIR}/bench ${CMAKE_BINARY_DIR}/bench)
endif()
