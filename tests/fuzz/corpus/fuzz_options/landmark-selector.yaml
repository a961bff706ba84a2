ranking: frank
sr: 0.2
max_landmarks: 0
candidate_radius_m: 60
relocalization_radius_m: 60
downlink_budget: 25000
downlink_burst_s: 2.0
cache_capacity: 20000
partitions: ["vehicle/car-1", "vehicle/*"]
