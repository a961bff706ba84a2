# DDS topic types: the only contract between services. idlc turns them into the C library
# perennial_idl (linked only by libs/dds and services); libs/msg embeds the same files as the
# MCAP schema text (omgidl), so this folder is the single source of truth for both.
#
# Rules for the .idl files: every type states its extensibility (@final, so Cyclone DDS writes
# plain XCDR1 that perennial::msg reproduces byte for byte), includes are written as
# "perennial/msg/<file>.idl", and preprocessor lines serve only as include guards and includes
# (the schema text drops every line that starts with '#').
set(PERENNIAL_IDL_FILES
  ${CMAKE_CURRENT_SOURCE_DIR}/perennial/msg/geometry.idl
  ${CMAKE_CURRENT_SOURCE_DIR}/perennial/msg/chunk.idl
  ${CMAKE_CURRENT_SOURCE_DIR}/perennial/msg/sensors.idl
  ${CMAKE_CURRENT_SOURCE_DIR}/perennial/msg/rig.idl
  ${CMAKE_CURRENT_SOURCE_DIR}/perennial/msg/vehicle.idl
  ${CMAKE_CURRENT_SOURCE_DIR}/perennial/msg/features.idl
  ${CMAKE_CURRENT_SOURCE_DIR}/perennial/msg/map.idl
  ${CMAKE_CURRENT_SOURCE_DIR}/perennial/msg/sim.idl
  ${CMAKE_CURRENT_SOURCE_DIR}/perennial/msg/localization.idl
  ${CMAKE_CURRENT_SOURCE_DIR}/perennial/msg/upload.idl
  ${CMAKE_CURRENT_SOURCE_DIR}/perennial/msg/service.idl)
set_property(GLOBAL PROPERTY PERENNIAL_IDL_FILES ${PERENNIAL_IDL_FILES})
set_property(GLOBAL PROPERTY PERENNIAL_IDL_BASE_DIR ${CMAKE_CURRENT_SOURCE_DIR})

idlc_generate(TARGET perennial_idl_generated
  BASE_DIR ${CMAKE_CURRENT_SOURCE_DIR}
  INCLUDES ${CMAKE_CURRENT_SOURCE_DIR}
  FILES ${PERENNIAL_IDL_FILES})

# idlc_generate gives an INTERFACE target whose sources every consumer would compile again;
# one static library compiles them once. Generated code is not ours: no -Werror here.
get_target_property(_idl_generated_sources perennial_idl_generated INTERFACE_SOURCES)
add_library(perennial_idl STATIC ${_idl_generated_sources})
add_dependencies(perennial_idl perennial_idl_generated_generate)
target_include_directories(perennial_idl SYSTEM PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(perennial_idl PUBLIC CycloneDDS::ddsc)
add_library(perennial::idl ALIAS perennial_idl)
