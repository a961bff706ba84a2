# One test executable per *_test.cc file.
file(GLOB IO_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
foreach(src IN LISTS IO_TESTS)
  get_filename_component(name ${src} NAME_WE)
  string(REGEX REPLACE "_test$" "" name ${name})
  perennial_add_test(io_${name} SOURCES ${src} LINK perennial::io nlohmann_json::nlohmann_json)
endforeach()
