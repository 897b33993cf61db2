-- 0003_fitness_paths: the FOLLOW_PATH fitness (docs/model.md 5.8), as
-- migrations/0008 does for SQLite: the path as little-endian doubles (points,
-- and one time per point or none), empty for every other fitness, and each
-- done genome's path error (NULL before, read as 0).
ALTER TABLE populations ADD COLUMN fitness_path bytea NOT NULL DEFAULT ''
  CHECK (length(fitness_path) % 8 = 0);
ALTER TABLE populations ADD COLUMN fitness_path_times bytea NOT NULL DEFAULT ''
  CHECK (length(fitness_path_times) % 8 = 0);
ALTER TABLE genomes ADD COLUMN path_error double precision;
