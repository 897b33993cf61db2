-- 0002_users: accounts (API tokens) and population owners.
--
-- A user is a name and the SHA-256 of its API token (lowercase hex); the token
-- itself is shown once, by `evod user add`, and never stored. Revoking sets
-- revoked_ms; re-adding a revoked name gives it a new token and clears it.
CREATE TABLE users (
  name TEXT PRIMARY KEY
    CHECK (length(name) BETWEEN 1 AND 64
           AND name NOT GLOB '*[^A-Za-z0-9_.-]*'),
  token_sha256 TEXT NOT NULL UNIQUE
    CHECK (length(token_sha256) = 64
           AND token_sha256 NOT GLOB '*[^0-9a-f]*'),
  created_ms INTEGER NOT NULL,
  revoked_ms INTEGER  -- NULL while the token is valid
) STRICT, WITHOUT ROWID;

-- Who created the population: a user name, '' when made without
-- authentication (evod --insecure-no-auth) or before this migration.
ALTER TABLE populations ADD COLUMN owner TEXT NOT NULL DEFAULT '';
