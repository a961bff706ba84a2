# Recordings: the MCAP reader and writer, typed recordings of msg types, sortie reading, frame
# slices. Sources are globbed so that each format is one .cc next to its header.
file(GLOB IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
perennial_add_library(io
  SOURCES ${IO_SOURCES}
  PUBLIC_LINK perennial::msg perennial::eval perennial::geometry perennial::common
  PRIVATE_LINK PkgConfig::ZSTD PkgConfig::LZ4 ZLIB::ZLIB)
