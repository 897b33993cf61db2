-- 0002_leases (PostgreSQL): several coordinators on one database
-- (`evod --shared-db`, server/storage/pg_coordination.h).
--
-- * population_leases: which coordinator drives a population's evaluation and
--   breeding. A lease is taken when free or expired, renewed while its holder
--   lives and deleted when the holder stops or the population goes. Expiry is
--   the database server's clock (clock_timestamp()), so the coordinators'
--   clocks do not matter. Every lease change goes through the writer lock.
-- * Change notifications: a write made by a shared coordinator (its write
--   transactions set evo.coordinator to its name) notifies channel
--   evo_changes with "<population id> <coordinator>" for every population it
--   touched, when it commits. The other coordinators wake their watch streams
--   with it, and the holder of the lease picks up new work. Writes made
--   without evo.coordinator (`evod user`) notify nothing. A coordinator alone
--   on the database turns the triggers off at start (nobody listens, and
--   their transition tables cost its writes), and a shared one turns them
--   on (server/storage/pg_store.cc, SetChangeTriggers).

CREATE TABLE population_leases (
  population_id bigint PRIMARY KEY
    REFERENCES populations (id) ON DELETE CASCADE,
  holder text NOT NULL CHECK (holder <> ''),
  expires_at timestamptz NOT NULL
);

CREATE INDEX population_leases_by_holder ON population_leases (holder);

-- Notifies evo_changes once per population in `ids` (duplicates within a
-- transaction are folded by PostgreSQL).
CREATE FUNCTION evo_notify_populations(ids bigint[]) RETURNS void
LANGUAGE plpgsql AS $$
DECLARE
  origin text := current_setting('evo.coordinator', true);
  id bigint;
BEGIN
  IF origin IS NULL OR origin = '' THEN
    RETURN;
  END IF;
  FOREACH id IN ARRAY ids LOOP
    PERFORM pg_notify('evo_changes', id::text || ' ' || origin);
  END LOOP;
END $$;

-- Statement triggers: the rows changed carry a population_id (genomes,
-- sessions) or are populations (id), or are a session's events.
CREATE FUNCTION evo_rows_changed() RETURNS trigger
LANGUAGE plpgsql AS $$
BEGIN
  IF TG_TABLE_NAME = 'populations' THEN
    PERFORM evo_notify_populations(ARRAY(SELECT DISTINCT id FROM changed_rows));
  ELSIF TG_TABLE_NAME = 'session_events' THEN
    PERFORM evo_notify_populations(ARRAY(
      SELECT DISTINCT s.population_id
        FROM changed_rows e JOIN sessions s ON s.id = e.session_id));
  ELSE
    PERFORM evo_notify_populations(
      ARRAY(SELECT DISTINCT population_id FROM changed_rows));
  END IF;
  RETURN NULL;
END $$;

-- Transition tables allow one event per trigger, hence a trigger each.
CREATE TRIGGER genomes_inserted AFTER INSERT ON genomes
  REFERENCING NEW TABLE AS changed_rows
  FOR EACH STATEMENT EXECUTE FUNCTION evo_rows_changed();
CREATE TRIGGER genomes_updated AFTER UPDATE ON genomes
  REFERENCING NEW TABLE AS changed_rows
  FOR EACH STATEMENT EXECUTE FUNCTION evo_rows_changed();
CREATE TRIGGER populations_updated AFTER UPDATE ON populations
  REFERENCING NEW TABLE AS changed_rows
  FOR EACH STATEMENT EXECUTE FUNCTION evo_rows_changed();
CREATE TRIGGER populations_deleted AFTER DELETE ON populations
  REFERENCING OLD TABLE AS changed_rows
  FOR EACH STATEMENT EXECUTE FUNCTION evo_rows_changed();
CREATE TRIGGER session_events_inserted AFTER INSERT ON session_events
  REFERENCING NEW TABLE AS changed_rows
  FOR EACH STATEMENT EXECUTE FUNCTION evo_rows_changed();
CREATE TRIGGER sessions_deleted AFTER DELETE ON sessions
  REFERENCING OLD TABLE AS changed_rows
  FOR EACH STATEMENT EXECUTE FUNCTION evo_rows_changed();
