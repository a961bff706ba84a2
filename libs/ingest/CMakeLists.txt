# The ingest of a returned sortie: the map update (mapping), then the summarization back to the
# landmark budget after a rich session (summarization); what `perennial ingest` and the ingest
# service run. After summarization in the layer order, which the map update cannot call.
perennial_add_library(ingest
  SOURCES src/ingest.cc
  PUBLIC_LINK perennial::mapping perennial::summarization perennial::map nlohmann_json::nlohmann_json)
