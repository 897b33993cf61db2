-- 0008_fitness_paths: the FOLLOW_PATH fitness (docs/model.md 5.8).
--
-- A population that follows a drawn path keeps it bit-exact, as genes are
-- kept (0001): 8 bytes per double, the IEEE bits little-endian. fitness_path
-- holds the points (dims doubles each), fitness_path_times one time per point
-- or nothing. Populations of every other fitness have empty blobs (rows from
-- before this migration: NULL, read the same).
ALTER TABLE populations ADD COLUMN fitness_path BLOB
  CHECK (fitness_path IS NULL OR length(fitness_path) % 8 = 0);
ALTER TABLE populations ADD COLUMN fitness_path_times BLOB
  CHECK (fitness_path_times IS NULL OR length(fitness_path_times) % 8 = 0);

-- A done genome's path error (0 without a path; NULL before this migration,
-- read as 0, which is what those evaluations had).
ALTER TABLE genomes ADD COLUMN path_error ANY
  CHECK (path_error IS NULL OR typeof(path_error) = 'real');
