-- 0006_session_departures: who left a session, and how.
--
-- A join code must not undo the owner's decisions: a member who leaves and
-- joins again with the code gets back the role it had (a watcher stays a
-- watcher), and a member the owner removed (removed = 1) cannot rejoin by code
-- at all; only the owner's invitation (which deletes the row) brings it back.
-- A row is deleted when the user becomes a member again. Members who left
-- before this migration are not recorded.
CREATE TABLE session_departures (
  session_id INTEGER NOT NULL REFERENCES sessions (id) ON DELETE CASCADE,
  user TEXT NOT NULL,
  role INTEGER NOT NULL CHECK (role IN (1, 2)),
  removed INTEGER NOT NULL CHECK (removed IN (0, 1)),
  left_ms INTEGER NOT NULL,
  PRIMARY KEY (session_id, user)
) STRICT, WITHOUT ROWID;
