# Layer order (PERENNIAL_LIBS in the top-level CMakeLists.txt); each library may depend only on
# those before it:
#   common -> geometry -> msg -> map -> eval -> io -> datasets -> features -> localization
#     -> mapping -> summarization -> ingest -> sim -> dds
#   msg       the message types and their CDR; links common, geometry (the rig conversion), Eigen
#             and zlib (CRC-32 of chunks) only
#   eval      trajectories and their errors; before io because a sortie's ground truth is an
#             eval::Trajectory and the EuRoC importer reads TUM ground truth
#   io        MCAP recordings and sorties (msg, eval); datasets imports into recordings (io)
#   ingest    a sortie's map update then the summarization back to the budget: after summarization,
#             since mapping (the update in two phases) may not call it
#   dds       (the only library that includes dds/dds.h) depends on msg and the generated idl
#             types, not on io: a service links MCAP only when it records.
foreach(lib IN LISTS PERENNIAL_LIBS)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${lib}/CMakeLists.txt)
    add_subdirectory(${lib})
  endif()
endforeach()
