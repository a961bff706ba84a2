# A vehicle of a two-host deployment (the cloud runs cloud.yaml): camera front-end, odometry and
# pose solver of vehicle car-1. Installed as /etc/perennial/vehicle.yaml and run by
# deploy/systemd/perennial-launch@.service as perennial-launch@vehicle; another vehicle gets a copy
# with its own id in the names and the vehicle options.
#
# The vehicle Cyclone DDS profile (deploy/cyclonedds/vehicle.xml) reads PERENNIAL_DDS_INTERFACE
# (the uplink, e.g. wlan0) and PERENNIAL_CLOUD_PEER (the cloud host's address) from the
# environment: /etc/perennial/vehicle.env under systemd. Both hosts must use the same discovery
# tag ($PERENNIAL_DDS_TAG, --tag, or the default perennial) and domain id.
dds: {profile: vehicle, domain_id: 0}
restart: {initial_backoff_s: 0.5, max_backoff_s: 10, reset_after_s: 30}
services:
  - name: camera-frontend-car-1
    service: camera-frontend
    options: {vehicle: car-1}
  - name: odometry-car-1
    service: odometry
    options: {vehicle: car-1}
  # selection_timeout_ms: how long a request waits for its answer before the frame is solved on
  # the cache (or, with an empty cache, lost). A cold cache's first selection is the largest
  # answer, 80-160 kB (bench/downlink); over a 1 Mbit/s downlink that alone is 0.6-1.3 s, plus a
  # new selection writer's discovery, so the loopback default of 1 s would lose a sortie's first
  # frame on every such link (deploy/two-host.sh measured it). Later answers are deltas of a few kB;
  # after a fallback the pose solver waits only degraded_timeout_ms for them.
  - name: pose-solver-car-1
    service: pose-solver
    options: {vehicle: car-1, selection_timeout_ms: 3000}
