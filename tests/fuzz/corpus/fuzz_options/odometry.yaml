vehicle: car-1
merge_ms: 0
