-- 0004_map_elites: a population's MAP-Elites grid (docs/model.md 6.9), as
-- migrations/0009 does for SQLite: 8 little-endian doubles (x measure, min,
-- max, bins, then y's), empty for the plain genetic algorithm.
ALTER TABLE populations ADD COLUMN map_elites bytea NOT NULL DEFAULT ''
  CHECK (length(map_elites) IN (0, 64));
