# bench/fleet/run.sh's mesh: the cloud side under measure (map store and landmark selector, the
# selector's defaults: Ω(f_rank, 0.2), no cap) and one vehicle, car-1 (odometry and pose solver),
# whose requests are recorded once for bench_fleet to replay as N vehicles. run.sh pins the
# whole launch to one core; the vehicle idles while bench_fleet runs.
dds: {profile: loopback, domain_id: 0}
restart: {initial_backoff_s: 0.5, max_backoff_s: 10, reset_after_s: 30}
services:
  - name: map-store
    service: map-store
  - name: landmark-selector
    service: landmark-selector
  - name: odometry-car-1
    service: odometry
    options: {vehicle: car-1}
  - name: pose-solver-car-1
    service: pose-solver
    options: {vehicle: car-1}
