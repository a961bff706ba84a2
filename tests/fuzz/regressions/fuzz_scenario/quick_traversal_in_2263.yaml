# A tiny world for tests: a 120 m street with every landmark kind, driven six times from midday
# into the night of one November day. The second night (19:40) did not build the map that the
# first five sorties grow, so localizing it measures a night against a different night's landmarks.
# Generates in about a second.
name: quick
description: "Test world: one short street, noon to night"
world:
  latitude_deg: 47.4
  route:
    - [0, 0]
    - [70, 0]
    - [110, 30]
  corner_radius_m: 10
  facades:
    side: both
    offset_m: [9, 10]
    length_m: [10, 25]
    height_m: [6, 14]
    gap_m: [1, 5]
    landmarks_per_m2: 1.5
    lit_fraction: 0.1
  trees:
    side: left
    offset_m: [6, 7]
    spacing_m: [12, 18]
    landmarks_per_tree: 150
  poles:
    side: right
    offset_m: [6, 6.5]
    spacing_m: [20, 25]
    landmarks_per_pole: 15
    street_light_fraction: 0.5
    lit_radius_m: 8
  ground:
    half_width_m: 6
    markings_per_m: 4
    shadows_per_m: 3
    snow_per_m: 4
  parking:
    side: right
    offset_m: 4.2
    rows: 1
    slot_length_m: 5.5
    occupancy: 0.8
    mean_stay_h: 3
    variants: 3
    landmarks_per_car: 40
vehicle:
  speed_kmh: 36
camera:
  max_keypoints: 300
traversals:
  - {date: 2017-11-20, time: "11:48", weather: sunny}
  - {date: 2263-01-01, time: "12:30", weather: sunny}
  - {date: 2017-11-20, time: "16:45", weather: sunny}
  - {date: 2017-11-20, time: "17:15", weather: sunny}
  - {date: 2017-11-20, time: "18:30", weather: sunny}
  - {date: 2017-11-20, time: "19:40", weather: sunny}
