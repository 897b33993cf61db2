-- 0001_initial: populations, genomes and their parents.
--
-- Conventions (see server/storage/sqlite_store.h):
--  * Every table is STRICT: a value of the wrong type is an error, never
--    silently converted.
--  * Doubles are columns of type ANY with a CHECK that they hold a REAL. Not
--    REAL: SQLite writes an integral value of a REAL-affinity column as an
--    integer, which turns -0.0 into +0.0. An ANY column of a STRICT table keeps
--    the 8-byte IEEE double exactly as bound. NaN cannot be stored (SQLite
--    turns it into NULL); the store rejects it before it gets here.
--  * uint64 values (seeds, trace hashes) are INTEGER: the two's-complement
--    int64 with the same bits.
--  * Enums are INTEGER, their C++ values (server/storage/store.h,
--    server/evolution/breeding.h). Booleans are INTEGER 0 / 1.
--  * Times are Unix milliseconds.
--  * Ids are AUTOINCREMENT: never reused, even after the newest row is
--    deleted (genome ids are referenced as parents from other populations).
--
-- Migrations run inside a transaction (BEGIN IMMEDIATE ... COMMIT), so they
-- must not change PRAGMAs that are no-ops inside one (foreign_keys).

CREATE TABLE populations (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  display_name TEXT NOT NULL,
  species TEXT NOT NULL,
  size INTEGER NOT NULL,  -- genomes bred per generation
  seed INTEGER NOT NULL,  -- uint64 as int64

  -- sim::Settings, one column per field.
  duration_s ANY NOT NULL CHECK (typeof(duration_s) = 'real'),
  frame_rate ANY NOT NULL CHECK (typeof(frame_rate) = 'real'),
  steps_per_second INTEGER NOT NULL,
  gravity ANY NOT NULL CHECK (typeof(gravity) = 'real'),
  restitution ANY NOT NULL CHECK (typeof(restitution) = 'real'),
  restitution_threshold ANY NOT NULL
    CHECK (typeof(restitution_threshold) = 'real'),
  friction ANY NOT NULL CHECK (typeof(friction) = 'real'),
  linear_damping ANY NOT NULL CHECK (typeof(linear_damping) = 'real'),
  angular_damping ANY NOT NULL CHECK (typeof(angular_damping) = 'real'),
  impulse_iterations INTEGER NOT NULL,
  muscle_strength ANY NOT NULL CHECK (typeof(muscle_strength) = 'real'),

  -- evolution::BreedingSettings, one column per field.
  mutation_rate ANY NOT NULL CHECK (typeof(mutation_rate) = 'real'),
  mutation_sigma ANY NOT NULL CHECK (typeof(mutation_sigma) = 'real'),
  crossover INTEGER NOT NULL,     -- CrossoverMode
  reproduction INTEGER NOT NULL,  -- ReproductionMode
  selection INTEGER NOT NULL,     -- SelectionMode
  tournament_size INTEGER NOT NULL,
  elitism INTEGER NOT NULL,
  vote_weight ANY NOT NULL CHECK (typeof(vote_weight) = 'real'),
  picks_only INTEGER NOT NULL CHECK (picks_only IN (0, 1)),

  fitness_metric INTEGER NOT NULL,  -- FitnessMetric
  generation INTEGER NOT NULL,         -- newest generation that exists
  target_generation INTEGER NOT NULL,  -- Evolve's goal; == generation when idle
  create_time_ms INTEGER NOT NULL
) STRICT;

CREATE TABLE genomes (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  population_id INTEGER NOT NULL
    REFERENCES populations (id) ON DELETE CASCADE,
  generation INTEGER NOT NULL,
  idx INTEGER NOT NULL,  -- position within the generation (child index)
  genes BLOB NOT NULL CHECK (length(genes) % 8 = 0),  -- little-endian doubles
  origin INTEGER NOT NULL,  -- evolution::Origin
  seed INTEGER NOT NULL,    -- uint64 as int64
  creator TEXT NOT NULL,    -- user name, '' for the server
  state INTEGER NOT NULL CHECK (state BETWEEN 0 AND 3),  -- GenomeState

  -- The evaluation, when state = 2 (done); NULL otherwise.
  fitness ANY CHECK (fitness IS NULL OR typeof(fitness) = 'real'),
  displacement ANY CHECK (displacement IS NULL OR typeof(displacement) = 'real'),
  distance ANY CHECK (distance IS NULL OR typeof(distance) = 'real'),
  head_height ANY CHECK (head_height IS NULL OR typeof(head_height) = 'real'),
  trace_hash INTEGER,  -- uint64 as int64

  error TEXT NOT NULL DEFAULT '',  -- the failure, when state = 3 (failed)
  create_time_ms INTEGER NOT NULL,
  CHECK ((state = 2) = (fitness IS NOT NULL))
) STRICT;

-- The members of a generation, in breeding order; also assigns AddGenomes'
-- next index (MAX(idx) + 1) and keeps the index unique. Queries filtered by
-- generation name it (INDEXED BY): without statistics the planner would rather
-- walk the whole population in id order.
CREATE UNIQUE INDEX genomes_by_generation
  ON genomes (population_id, generation, idx);

-- A population's genomes by id (ListGenomes, and the ON DELETE CASCADE from
-- populations). Every index ends with the rowid, here the genome id.
CREATE INDEX genomes_by_population ON genomes (population_id);

-- A population's genomes in one state, by id.
CREATE INDEX genomes_by_state ON genomes (population_id, state);

-- A population's done genomes, best first: ListGenomes' fitness order. Partial:
-- only done genomes have a fitness.
CREATE INDEX genomes_by_fitness ON genomes (population_id, fitness DESC, id)
  WHERE state = 2;

-- Every unfinished (pending or running) genome, by id: ListUnfinished and
-- CountUnfinished after a restart. Partial, so it stays small. (On id, not on
-- state: the rows come out in id order, with no sort.)
CREATE INDEX genomes_unfinished ON genomes (id) WHERE state < 2;

-- A genome's parents, in order. parent_id has no foreign key: a parent may be in
-- another population, or deleted with its population.
CREATE TABLE genome_parents (
  genome_id INTEGER NOT NULL REFERENCES genomes (id) ON DELETE CASCADE,
  position INTEGER NOT NULL,
  parent_id INTEGER NOT NULL,
  PRIMARY KEY (genome_id, position)
) STRICT, WITHOUT ROWID;
