-- 0009_map_elites: a population may breed as a map of gaits (MAP-Elites,
-- docs/model.md 6.9). Its grid is 8 little-endian doubles, as genes are kept
-- (0001): x measure, x min, x max, x bins, then the same for y. Empty (or NULL,
-- for rows from before this migration) for a population bred by the plain
-- genetic algorithm.
ALTER TABLE populations ADD COLUMN map_elites BLOB
  CHECK (map_elites IS NULL OR length(map_elites) IN (0, 64));
