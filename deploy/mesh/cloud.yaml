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
  - name: landmark-selector
    service: landmark-selector
  - name: ingest
    service: ingest
  - name: summarizer
    service: summarizer
