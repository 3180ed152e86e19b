# Layering checks that need the build's own targets. The streaming runtime links no device or
# file library: PortAudio and libsndfile belong to the edge module motus_io. Each library's link
# closure (what a program linking it gets, imported targets followed to their files) is written
# at configure time; the tests read those lists, so a new dependency fails ctest, not a review.
function(motus_link_closure target out_file)
  set(seen "")
  set(todo ${target})
  while(todo)
    list(POP_FRONT todo item)
    # $<LINK_ONLY:x> (a static library's private dependency) still reaches the final link.
    string(REGEX REPLACE "^\\$<LINK_ONLY:(.*)>$" "\\1" item "${item}")
    if(item STREQUAL "" OR item IN_LIST seen)
      continue()
    endif()
    list(APPEND seen ${item})
    if(TARGET ${item})
      get_target_property(real ${item} ALIASED_TARGET)
      if(real)
        list(APPEND todo ${real})
      endif()
      foreach(prop INTERFACE_LINK_LIBRARIES IMPORTED_LOCATION IMPORTED_LOCATION_RELEASE)
        get_target_property(v ${item} ${prop})
        if(v)
          list(APPEND todo ${v})
        endif()
      endforeach()
    endif()
  endwhile()
  list(JOIN seen "\n" text)
  file(WRITE ${out_file} "${text}\n")
endfunction()

foreach(lib motus_stream motus_io)
  motus_link_closure(${lib} ${CMAKE_CURRENT_BINARY_DIR}/${lib}.links)
endforeach()
set(device_io "portaudio|sndfile")
add_test(NAME layers.stream_links_no_device_io
  COMMAND ${CMAKE_COMMAND} -DLINKS=${CMAKE_CURRENT_BINARY_DIR}/motus_stream.links -DPATTERN=${device_io} -DEXPECT=absent
          -P ${CMAKE_CURRENT_SOURCE_DIR}/check_links.cmake)
# The control: the same check finds them where they belong, so the first test cannot pass by
# reading an empty list.
add_test(NAME layers.io_links_device_io
  COMMAND ${CMAKE_COMMAND} -DLINKS=${CMAKE_CURRENT_BINARY_DIR}/motus_io.links -DPATTERN=${device_io} -DEXPECT=present
          -P ${CMAKE_CURRENT_SOURCE_DIR}/check_links.cmake)
set_tests_properties(layers.stream_links_no_device_io layers.io_links_device_io PROPERTIES LABELS layers)
