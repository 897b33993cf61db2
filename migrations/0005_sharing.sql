-- 0005_sharing: the MEMBERS visibility, session events, and the gallery.
--
-- members_read = 1 makes a private (visibility 1) population readable by the
-- members of its sessions: storage::Visibility::kMembers. It is a column of its
-- own because 0003's CHECK (visibility IN (1, 2)) cannot be altered without
-- rebuilding the populations table, which the genomes and sessions reference.
-- visibility 2 (public) ignores it.
ALTER TABLE populations ADD COLUMN members_read INTEGER NOT NULL DEFAULT 0
  CHECK (members_read IN (0, 1));

-- What happened in a session, in order (id), for WatchSession: kind is
-- storage::SessionEventKind. actor did it ('' for the server's own Evolve
-- run); subject is the member concerned by a joined / role / left event;
-- value is a vote's +1 / -1 / 0 or a pick's 1 / 0; generation is the
-- population's current one after the event. Rows go with their session.
CREATE TABLE session_events (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  session_id INTEGER NOT NULL REFERENCES sessions (id) ON DELETE CASCADE,
  kind INTEGER NOT NULL CHECK (kind BETWEEN 1 AND 7),
  actor TEXT NOT NULL,
  subject TEXT NOT NULL,
  role INTEGER NOT NULL CHECK (role IN (0, 1, 2)),
  genome_id INTEGER NOT NULL,
  value INTEGER NOT NULL,
  generation INTEGER NOT NULL,
  time_ms INTEGER NOT NULL
) STRICT;

CREATE INDEX session_events_by_session ON session_events (session_id, id);

-- Published genomes (Picbreeder's gallery): one entry per genome, with a title
-- and who published it. An entry goes with its genome (and so with the
-- genome's population).
CREATE TABLE gallery (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  genome_id INTEGER NOT NULL UNIQUE REFERENCES genomes (id) ON DELETE CASCADE,
  title TEXT NOT NULL,
  publisher TEXT NOT NULL,
  publish_time_ms INTEGER NOT NULL
) STRICT;
