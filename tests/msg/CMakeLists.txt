# One test executable per *_test.cc file. They link perennial::msg alone: the message types must
# not need MCAP, compression or OpenCV.
file(GLOB MSG_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
foreach(src IN LISTS MSG_TESTS)
  get_filename_component(name ${src} NAME_WE)
  string(REGEX REPLACE "_test$" "" name ${name})
  perennial_add_test(msg_${name} SOURCES ${src} LINK perennial::msg)
endforeach()
