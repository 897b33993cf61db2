-- 0003_visibility: who may see a population.
--
-- visibility is storage::Visibility: 1 private (the owner only), 2 public
-- (everyone reads, the owner writes). Existing populations become private;
-- those with owner '' (made without authentication) stay open to everyone
-- whatever their visibility (server/service/access.h).
ALTER TABLE populations ADD COLUMN visibility INTEGER NOT NULL DEFAULT 1
  CHECK (visibility IN (1, 2));
