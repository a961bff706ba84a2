# map-store options (services/map-store): the SQLite map, its id, chunk size, versions kept.
map: build/main/map.db
map_id: city
chunk_bytes: 65536
history: 8
