# motus._native, the compiled half of the `motus` Python package (apps/python/motus/). In the
# build tree it lands in <build>/python/motus/, which the package adds to its own search path
# when run from the source tree; `pip install .` (scikit-build-core) puts it inside the wheel.
find_package(pybind11 CONFIG REQUIRED)
pybind11_add_module(motus_py_native motus_native.cpp)
set_target_properties(motus_py_native PROPERTIES OUTPUT_NAME _native
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python/motus)
target_link_libraries(motus_py_native PRIVATE motus_batch motus_capi)
if(SKBUILD)
  install(TARGETS motus_py_native LIBRARY DESTINATION motus)
endif()
