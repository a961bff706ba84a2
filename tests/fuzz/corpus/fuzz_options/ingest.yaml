spool: /tmp/perennial-ingest
partitions:
  - vehicle/car-1
threshold_m: 0.10
min_localized: 0.95
keypoints: 500
adjustment: true
budget: 75000
solver: cbc
time_limit_s: 60
max_attempts: 3
commit_chunk_bytes: 65536
commit_timeout_s: 30
commit_resend_s: 2
summarize_timeout_s: 600
status_period_s: 1
keep_sorties: false
