# motus_batch: rendering many clips (manifests, one shared model over worker threads, atomic
# outputs), shared by `motus batch` and the Python package (motus.render_many, motus.ray).
file(GLOB batch_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(motus_batch STATIC ${batch_srcs})
target_link_libraries(motus_batch PUBLIC motus_all z)
