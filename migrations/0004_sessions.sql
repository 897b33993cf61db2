-- 0004_sessions: breeding sessions, their members, and every vote and pick.
--
-- A session breeds one population interactively. Its owner (the population's
-- owner) is a member with role 1 (breeder); role 2 is a watcher. join_code is
-- random and unique. A vote is +1 or -1 by one user on one genome (voting
-- again replaces it; withdrawing deletes the row); a pick marks a genome as a
-- parent candidate. Every vote and pick names its user and its session. A
-- genome's points are the sum of its votes (storage::GenomeRecord::points).
CREATE TABLE sessions (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  population_id INTEGER NOT NULL
    REFERENCES populations (id) ON DELETE CASCADE,
  owner TEXT NOT NULL,
  join_code TEXT NOT NULL UNIQUE,
  vote_weight ANY NOT NULL CHECK (typeof(vote_weight) = 'real'),
  picks_only INTEGER NOT NULL CHECK (picks_only IN (0, 1)),
  brood_size INTEGER NOT NULL CHECK (brood_size >= 1),
  create_time_ms INTEGER NOT NULL
) STRICT;

CREATE INDEX sessions_by_population ON sessions (population_id);

CREATE TABLE session_members (
  session_id INTEGER NOT NULL REFERENCES sessions (id) ON DELETE CASCADE,
  user TEXT NOT NULL,
  role INTEGER NOT NULL CHECK (role IN (1, 2)),
  joined_ms INTEGER NOT NULL,
  PRIMARY KEY (session_id, user)
) STRICT, WITHOUT ROWID;

CREATE TABLE votes (
  session_id INTEGER REFERENCES sessions (id) ON DELETE SET NULL,
  genome_id INTEGER NOT NULL REFERENCES genomes (id) ON DELETE CASCADE,
  user TEXT NOT NULL,
  value INTEGER NOT NULL CHECK (value IN (-1, 1)),
  updated_ms INTEGER NOT NULL,
  PRIMARY KEY (genome_id, user)
) STRICT, WITHOUT ROWID;

CREATE TABLE picks (
  session_id INTEGER REFERENCES sessions (id) ON DELETE SET NULL,
  genome_id INTEGER NOT NULL REFERENCES genomes (id) ON DELETE CASCADE,
  user TEXT NOT NULL,
  updated_ms INTEGER NOT NULL,
  PRIMARY KEY (genome_id, user)
) STRICT, WITHOUT ROWID;
