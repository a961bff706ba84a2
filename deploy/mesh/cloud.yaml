# The cloud host of a two-host deployment (the vehicles run vehicle.yaml): map store, landmark
# selector, ingest and summarizer. Installed as /etc/perennial/cloud.yaml and run by
# deploy/systemd/perennial-launch@.service as perennial-launch@cloud.
#
# The cloud Cyclone DDS profile (deploy/cyclonedds/cloud.xml) reads PERENNIAL_DDS_INTERFACE (the
# interface facing the vehicles) and PERENNIAL_VEHICLE_PEER (a vehicle to contact first) from the
# environment: /etc/perennial/cloud.env under systemd. Both hosts must use the same discovery tag
# ($PERENNIAL_DDS_TAG, --tag, or the default perennial) and domain id.
dds: {profile: cloud, domain_id: 0}
restart: {initial_backoff_s: 0.5, max_backoff_s: 10, reset_after_s: 30}
services:
  - name: map-store
    service: map-store
    options: {map: /var/lib/perennial/map.db}   # systemd's StateDirectory; --map overrides it
  # max_landmarks 1800 (m of Ω(f, sr, m), IROS 2016's): a fleet's selector. On the City against a
  # one-session map (sortie 01: 13,986 candidates at the median, 3,130 selected on average
  # uncapped) the cap keeps every frame localized at 7-10 mm instead of 5-8 mm, cuts localize's
  # iteration from 6.8 to 4.0 ms and the downlink from 26.8 to 20.9 kB/s, and lets one core of
  # map store and selector serve 50 vehicles at 12.5 Hz (p99 3.6 ms) where uncapped it serves 25
  # (bench/fleet/README.md).
  - name: landmark-selector
    service: landmark-selector
    options: {max_landmarks: 1800}
  - name: ingest
    service: ingest
  - name: summarizer
    service: summarizer
