# The whole mesh on one machine, over loopback: the cloud services and one vehicle, car-1.
#
#   build/bin/perennial launch deploy/mesh/loopback.yaml [--map FILE] [--tag TAG]
#
# Run it from the repository's root: the map path below is relative to the working directory of
# `perennial launch` (only options_file and *.xml paths are relative to this file). No dds.tag
# here, so $PERENNIAL_DDS_TAG or --tag can keep two meshes on one machine apart (default:
# perennial). See README.md in this folder for the format.
dds: {profile: loopback, domain_id: 0}
restart: {initial_backoff_s: 0.5, max_backoff_s: 10, reset_after_s: 30}
services:
  # Cloud side.
  - name: map-store
    service: map-store
    options: {map: build/main/map.db}
  - name: landmark-selector
    service: landmark-selector
  - name: ingest
    service: ingest
  - name: summarizer
    service: summarizer
  # Vehicle car-1. The camera front-end idles until images arrive.
  - name: camera-frontend-car-1
    service: camera-frontend
    options: {vehicle: car-1}
  - name: odometry-car-1
    service: odometry
    options: {vehicle: car-1}
  - name: pose-solver-car-1
    service: pose-solver
    options: {vehicle: car-1}
