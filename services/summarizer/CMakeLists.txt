# The summarizer: the landmark-budget ILP on a replica of the map, the removal committed through
# the map store.
perennial_add_library(summarizer_service SOURCES summarizer_service.cc
  PUBLIC_LINK perennial::service perennial::summarization)
target_include_directories(perennial_summarizer_service PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
perennial_add_service(perennial-summarizer SOURCES main.cc LINK perennial::summarizer_service)
