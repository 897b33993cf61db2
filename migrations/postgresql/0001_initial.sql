-- 0001_initial (PostgreSQL): the whole schema of SQLite's migrations 0001-0007,
-- in PostgreSQL's dialect. The PostgreSQL store (server/storage/pg_store.h)
-- numbers its migrations on their own, from this one.
--
-- Conventions (the SQLite ones, migrations/0001_initial.sql, translated):
--  * Doubles are double precision (IEEE binary64). The store sends and reads
--    them in binary, so every value, -0.0 and denormals included, is stored
--    bit-exact. NaN is refused by the store before it gets here.
--  * uint64 values (seeds, trace hashes) are bigint: the two's-complement int64
--    with the same bits.
--  * Enums are integer, their C++ values (server/storage/records.h,
--    server/evolution/breeding.h). Flags are boolean. Times are Unix ms.
--  * Ids are identity columns: never reused, even after the newest row is
--    deleted (genome ids are referenced as parents from other populations).
--    Writes take one writer lock (server/storage/pg_store.h), so ids also
--    commit in increasing order.
--  * "user" is a reserved word here: member columns are user_name.

CREATE TABLE populations (
  id bigint GENERATED ALWAYS AS IDENTITY PRIMARY KEY,
  display_name text NOT NULL,
  species text NOT NULL,
  size integer NOT NULL,
  seed bigint NOT NULL,

  -- sim::Settings, one column per field.
  duration_s double precision NOT NULL,
  frame_rate double precision NOT NULL,
  steps_per_second integer NOT NULL,
  gravity double precision NOT NULL,
  restitution double precision NOT NULL,
  restitution_threshold double precision NOT NULL,
  friction double precision NOT NULL,
  linear_damping double precision NOT NULL,
  angular_damping double precision NOT NULL,
  impulse_iterations integer NOT NULL,
  muscle_strength double precision NOT NULL,
  physics_version integer NOT NULL CHECK (physics_version IN (1, 2)),
  muscle_power double precision NOT NULL,
  upright_fraction double precision NOT NULL,

  -- evolution::BreedingSettings, one column per field.
  mutation_rate double precision NOT NULL,
  mutation_sigma double precision NOT NULL,
  crossover integer NOT NULL,
  reproduction integer NOT NULL,
  selection integer NOT NULL,
  tournament_size integer NOT NULL,
  elitism integer NOT NULL,
  vote_weight double precision NOT NULL,
  picks_only boolean NOT NULL,

  fitness_metric integer NOT NULL,
  generation bigint NOT NULL,         -- newest generation that exists
  target_generation bigint NOT NULL,  -- Evolve's goal; = generation when idle
  create_time_ms bigint NOT NULL,
  owner text NOT NULL,  -- '' when made without authentication
  -- storage::Visibility: 1 private, 2 public, 3 members (of its sessions).
  visibility integer NOT NULL CHECK (visibility IN (1, 2, 3))
);

CREATE INDEX populations_by_owner ON populations (owner);

CREATE TABLE genomes (
  id bigint GENERATED ALWAYS AS IDENTITY PRIMARY KEY,
  population_id bigint NOT NULL REFERENCES populations (id) ON DELETE CASCADE,
  generation bigint NOT NULL,
  idx integer NOT NULL,  -- position within the generation (child index)
  genes bytea NOT NULL CHECK (length(genes) % 8 = 0),  -- little-endian doubles
  origin integer NOT NULL,
  -- Parent genome ids, in order. No foreign key: a parent may be in another
  -- population, or deleted with its population.
  parents bigint[] NOT NULL,
  seed bigint NOT NULL,
  creator text NOT NULL,
  state smallint NOT NULL CHECK (state BETWEEN 0 AND 3),  -- GenomeState

  -- The evaluation, when state = 2 (done); NULL otherwise.
  fitness double precision,
  displacement double precision,
  distance double precision,
  head_height double precision,
  upright_displacement double precision,
  motor_clock double precision,
  trace_hash bigint,

  error text NOT NULL DEFAULT '',  -- the failure, when state = 3
  create_time_ms bigint NOT NULL,
  CHECK ((state = 2) = (fitness IS NOT NULL))
);

-- The members of a generation in breeding order; keeps the index unique and
-- gives AddGenomes' next one.
CREATE UNIQUE INDEX genomes_by_generation
  ON genomes (population_id, generation, idx);
-- A population's genomes by id, and by state then id.
CREATE INDEX genomes_by_population ON genomes (population_id, id);
CREATE INDEX genomes_by_state ON genomes (population_id, state, id);
-- ListGenomes' fitness order: done genomes only.
CREATE INDEX genomes_by_fitness ON genomes (population_id, fitness DESC, id)
  WHERE state = 2;
-- Every unfinished genome, by id (ListUnfinished after a restart).
CREATE INDEX genomes_unfinished ON genomes (id) WHERE state < 2;

CREATE TABLE users (
  name text PRIMARY KEY
    CHECK (name ~ '^[A-Za-z0-9_.-]{1,64}$'),
  token_sha256 text NOT NULL UNIQUE CHECK (token_sha256 ~ '^[0-9a-f]{64}$'),
  created_ms bigint NOT NULL,
  revoked_ms bigint  -- NULL while the token is valid
);

CREATE TABLE sessions (
  id bigint GENERATED ALWAYS AS IDENTITY PRIMARY KEY,
  population_id bigint NOT NULL REFERENCES populations (id) ON DELETE CASCADE,
  owner text NOT NULL,
  join_code text NOT NULL UNIQUE,
  vote_weight double precision NOT NULL,
  picks_only boolean NOT NULL,
  brood_size integer NOT NULL CHECK (brood_size >= 1),
  create_time_ms bigint NOT NULL
);

CREATE INDEX sessions_by_population ON sessions (population_id);

CREATE TABLE session_members (
  session_id bigint NOT NULL REFERENCES sessions (id) ON DELETE CASCADE,
  user_name text NOT NULL,
  role integer NOT NULL CHECK (role IN (1, 2)),
  joined_ms bigint NOT NULL,
  PRIMARY KEY (session_id, user_name)
);

CREATE INDEX session_members_by_user ON session_members (user_name, session_id);

-- Votes and picks stay when their session is deleted (session_id NULL).
CREATE TABLE votes (
  session_id bigint REFERENCES sessions (id) ON DELETE SET NULL,
  genome_id bigint NOT NULL REFERENCES genomes (id) ON DELETE CASCADE,
  user_name text NOT NULL,
  value integer NOT NULL CHECK (value IN (-1, 1)),
  updated_ms bigint NOT NULL,
  PRIMARY KEY (genome_id, user_name)
);

CREATE TABLE picks (
  session_id bigint REFERENCES sessions (id) ON DELETE SET NULL,
  genome_id bigint NOT NULL REFERENCES genomes (id) ON DELETE CASCADE,
  user_name text NOT NULL,
  updated_ms bigint NOT NULL,
  PRIMARY KEY (genome_id, user_name)
);

CREATE INDEX votes_by_session ON votes (session_id);
CREATE INDEX picks_by_session ON picks (session_id);

CREATE TABLE session_events (
  id bigint GENERATED ALWAYS AS IDENTITY PRIMARY KEY,
  session_id bigint NOT NULL REFERENCES sessions (id) ON DELETE CASCADE,
  kind integer NOT NULL CHECK (kind BETWEEN 1 AND 7),
  actor text NOT NULL,
  subject text NOT NULL,
  role integer NOT NULL CHECK (role IN (0, 1, 2)),
  genome_id bigint NOT NULL,
  value integer NOT NULL,
  generation bigint NOT NULL,
  time_ms bigint NOT NULL
);

CREATE INDEX session_events_by_session ON session_events (session_id, id);

CREATE TABLE session_departures (
  session_id bigint NOT NULL REFERENCES sessions (id) ON DELETE CASCADE,
  user_name text NOT NULL,
  role integer NOT NULL CHECK (role IN (1, 2)),
  removed boolean NOT NULL,
  left_ms bigint NOT NULL,
  PRIMARY KEY (session_id, user_name)
);

CREATE TABLE gallery (
  id bigint GENERATED ALWAYS AS IDENTITY PRIMARY KEY,
  genome_id bigint NOT NULL UNIQUE REFERENCES genomes (id) ON DELETE CASCADE,
  title text NOT NULL,
  publisher text NOT NULL,
  publish_time_ms bigint NOT NULL
);
