-- 0007_physics_versions: every population records the physics it evolves
-- under (docs/model.md 4 and 7), and every genome two more measures.
--
-- Everything stored before this migration was evaluated with physics
-- version 1, so the defaults below mark it so; it replays bit-identically
-- forever. New rows always bind every column explicitly (an unset
-- physics_version in a request means version 2, decided in the service).
ALTER TABLE populations ADD COLUMN physics_version INTEGER NOT NULL DEFAULT 1
  CHECK (physics_version IN (1, 2));
-- Version 2's muscle power (body weights x m/s; version 1 ignores it) and
-- UPRIGHT_DISPLACEMENT's fraction of the standing height (no motion). ANY
-- with a typeof check, as in 0001, keeps every double bit-exact (a REAL column
-- would store -0.0 as 0). SQLite gives existing rows an ANY column's default
-- 1.0 as the integer 1, so the columns are added without a default and set
-- here; every insert binds them.
ALTER TABLE populations ADD COLUMN muscle_power ANY
  CHECK (muscle_power IS NULL OR typeof(muscle_power) = 'real');
ALTER TABLE populations ADD COLUMN upright_fraction ANY
  CHECK (upright_fraction IS NULL OR typeof(upright_fraction) = 'real');
UPDATE populations SET muscle_power = 1.0, upright_fraction = 0.5;

-- The evaluation's upright displacement and motor clock rate, when done.
-- Genomes done before this migration have no upright displacement (NULL,
-- read as 0); their motor clock ran at exactly 1, as version 1's always does.
ALTER TABLE genomes ADD COLUMN upright_displacement ANY
  CHECK (upright_displacement IS NULL OR typeof(upright_displacement) = 'real');
ALTER TABLE genomes ADD COLUMN motor_clock ANY
  CHECK (motor_clock IS NULL OR typeof(motor_clock) = 'real');
UPDATE genomes SET motor_clock = 1.0 WHERE state = 2;
