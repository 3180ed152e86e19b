# One static library per module; each globs its own folder so modules can grow without
# editing this file. Dependencies follow the pipeline: core <- motion, model <- stream <- vtuber;
# complete (masked motion completion) sits beside stream, on model; io (audio files and sound
# cards) is the edge, on stream.

function(motus_module name dir)
  file(GLOB srcs CONFIGURE_DEPENDS ${dir}/*.cpp ${dir}/*.c)
  # *_win.cpp hold the Windows side of a platform seam: OSMesa has no place there (a hidden
  # GLFW window stands in, render/hidden_context_win.cpp), nor liblo (vtuber/vmc_packet_win.cpp).
  if(WIN32)
    list(FILTER srcs EXCLUDE REGEX "/(osmesa_[a-z]+|vmc_packet)\\.cpp$")
  else()
    list(FILTER srcs EXCLUDE REGEX "_win\\.cpp$")
  endif()
  if(NOT srcs)
    set(srcs ${CMAKE_CURRENT_SOURCE_DIR}/empty.cpp)
  endif()
  add_library(${name} STATIC ${srcs})
  target_include_directories(${name} PUBLIC ${CMAKE_SOURCE_DIR})
endfunction()

motus_module(motus_core ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(motus_core PUBLIC spdlog::spdlog nlohmann_json::nlohmann_json glm::glm Threads::Threads)

motus_module(motus_motion ${CMAKE_CURRENT_SOURCE_DIR}/motion)
target_link_libraries(motus_motion PUBLIC motus_core Ceres::ceres Eigen3::Eigen z)  # z: .npz members (deflate)

motus_module(motus_model ${CMAKE_CURRENT_SOURCE_DIR}/model)
target_include_directories(motus_model PUBLIC ${OPENBLAS_INCLUDE})
target_link_libraries(motus_model PUBLIC motus_core motus_motion ${OPENBLAS_LIB})

motus_module(motus_stream ${CMAKE_CURRENT_SOURCE_DIR}/stream)
target_link_libraries(motus_stream PUBLIC motus_core motus_motion motus_model
  PkgConfig::SAMPLERATE PkgConfig::FFTW fftw3)

# The edge: audio files, pipes and sound cards (runtime/io/audio_io.h). The streaming runtime and
# libmotus take samples from their host and link no device or file library
# (tests/layers checks motus_stream's link closure).
motus_module(motus_io ${CMAKE_CURRENT_SOURCE_DIR}/io)
target_link_libraries(motus_io PUBLIC motus_core motus_stream PkgConfig::SNDFILE PkgConfig::PORTAUDIO)

motus_module(motus_render ${CMAKE_CURRENT_SOURCE_DIR}/render)
# No OpenGL::GL: render loads every gl* entry point through the current context (gl_api.h);
# libOSMesa is dlopen()ed on first use (osmesa_raw.cpp), so only its headers are needed here.
target_link_libraries(motus_render PUBLIC motus_core motus_motion
  PkgConfig::GLFW ${OpenCV_LIBS} tinygltf PkgConfig::SNDFILE ${CMAKE_DL_LIBS})
target_include_directories(motus_render PUBLIC ${OSMESA_INCLUDE_DIRS})
target_include_directories(motus_render PUBLIC ${OpenCV_INCLUDE_DIRS})

motus_module(motus_complete ${CMAKE_CURRENT_SOURCE_DIR}/complete)
target_link_libraries(motus_complete PUBLIC motus_core motus_motion motus_model motus_stream)  # stream: speech features

# retrieval (the conversational motion library and its window search) reads capture with motion's
# importers, speech with stream's features, and keeps its file in model's safetensors container.
motus_module(motus_retrieval ${CMAKE_CURRENT_SOURCE_DIR}/retrieval)
target_link_libraries(motus_retrieval PUBLIC motus_core motus_motion motus_model motus_stream)
# Building a library reads capture and speech files, so it sits on the edge (motus_io); loading
# and searching one, which the engine does, stays free of file and device libraries.
get_target_property(retrieval_srcs motus_retrieval SOURCES)
list(FILTER retrieval_srcs EXCLUDE REGEX "/library_build\\.cpp$")
set_target_properties(motus_retrieval PROPERTIES SOURCES "${retrieval_srcs}")
add_library(motus_library_build STATIC ${CMAKE_CURRENT_SOURCE_DIR}/retrieval/library_build.cpp)
target_link_libraries(motus_library_build PUBLIC motus_retrieval motus_io)

motus_module(motus_vtuber ${CMAKE_CURRENT_SOURCE_DIR}/vtuber)
target_link_libraries(motus_vtuber PUBLIC motus_core motus_motion motus_stream PkgConfig::HIDAPI lo)

# Everything, for the CLI, the plugin and end-to-end tests.
add_library(motus_all INTERFACE)
target_link_libraries(motus_all INTERFACE motus_core motus_motion motus_model motus_complete motus_stream motus_io motus_render motus_vtuber motus_retrieval motus_library_build)
