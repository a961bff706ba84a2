# DDS Security of the mesh (deploy/security/make-fleet.sh): the fleet's policy enforced by Cyclone's
# plugins in one process (fleet), and the launched mesh run secured (mesh). Each test makes its
# certificates into a temporary folder with the script (openssl).
perennial_add_test(security_fleet SOURCES fleet_test.cc LINK perennial::dds LABELS security)
perennial_add_test(security_mesh SOURCES mesh_test.cc LINK nlohmann_json::nlohmann_json LABELS security)
add_dependencies(test_security_mesh perennial perennial-map-store perennial-landmark-selector
                 perennial-pose-solver perennial-odometry perennial-ingest perennial-summarizer
                 perennial-camera-frontend)
