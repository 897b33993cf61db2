// The PostgreSQL store's SQL for breeding sessions, votes, picks, events and
// the gallery (migrations/postgresql/0001_initial.sql).
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "server/base/status_macros.h"
#include "server/storage/pg_statements.h"

namespace evo::storage::internal {

absl::StatusOr<int64_t> InsertSession(PgConnection& db,
                                      const SessionRecord& session) {
  return db.QueryInt(
      "INSERT INTO sessions (population_id, owner, join_code, vote_weight, "
      "picks_only, brood_size, create_time_ms) "
      "VALUES ($1, $2, $3, $4, $5, $6, $7) RETURNING id",
      PgParams()
          .Int(session.population_id)
          .Text(session.owner)
          .Text(session.join_code)
          .Double(session.vote_weight)
          .Bool(session.picks_only)
          .Int(session.brood_size)
          .Int(session.create_time_ms));
}

absl::StatusOr<std::optional<int64_t>> FindSessionIdByCode(
    PgConnection& db, const std::string& join_code) {
  EVO_ASSIGN_OR_RETURN(const PgResult r,
                       db.Query("SELECT id FROM sessions WHERE join_code = $1",
                                PgParams().Text(join_code)));
  if (r.rows() == 0) return std::optional<int64_t>();
  return std::optional<int64_t>(r.Int(0, 0));
}

absl::StatusOr<SessionRecord> LoadSession(PgConnection& db, int64_t id) {
  EVO_ASSIGN_OR_RETURN(
      const PgResult r,
      db.Query("SELECT id, population_id, owner, join_code, vote_weight, "
               "picks_only, brood_size, create_time_ms "
               "FROM sessions WHERE id = $1",
               PgParams().Int(id)));
  if (r.rows() == 0) return SessionNotFound(id);
  SessionRecord session;
  session.id = r.Int(0, 0);
  session.population_id = r.Int(0, 1);
  session.owner = r.Text(0, 2);
  session.join_code = r.Text(0, 3);
  session.vote_weight = r.Double(0, 4);
  session.picks_only = r.Bool(0, 5);
  session.brood_size = static_cast<int>(r.Int(0, 6));
  session.create_time_ms = r.Int(0, 7);
  // COLLATE "C": byte order, as SQLite's BINARY collation sorts.
  EVO_ASSIGN_OR_RETURN(
      const PgResult members,
      db.Query("SELECT user_name, role FROM session_members "
               "WHERE session_id = $1 ORDER BY user_name COLLATE \"C\"",
               PgParams().Int(id)));
  for (int row = 0; row < members.rows(); ++row) {
    session.members.push_back(
        {members.Text(row, 0), static_cast<SessionRole>(members.Int(row, 1))});
  }
  return session;
}

absl::Status UpsertMember(PgConnection& db, int64_t session_id,
                          const SessionMember& member, int64_t now_ms) {
  return db
      .Query(
          "INSERT INTO session_members (session_id, user_name, role, "
          "joined_ms) VALUES ($1, $2, $3, $4) "
          "ON CONFLICT (session_id, user_name) DO UPDATE SET role = $3",
          PgParams()
              .Int(session_id)
              .Text(member.user)
              .Int(static_cast<int>(member.role))
              .Int(now_ms))
      .status();
}

absl::StatusOr<bool> UserExists(PgConnection& db, const std::string& name) {
  EVO_ASSIGN_OR_RETURN(const PgResult r,
                       db.Query("SELECT 1 FROM users WHERE name = $1 "
                                "AND revoked_ms IS NULL",
                                PgParams().Text(name)));
  return r.rows() > 0;
}

absl::Status SetBreedingMode(PgConnection& db, int64_t population_id,
                             double vote_weight, bool picks_only) {
  EVO_ASSIGN_OR_RETURN(
      const PgResult r,
      db.Query(
          "UPDATE populations SET vote_weight = $2, picks_only = $3 "
          "WHERE id = $1",
          PgParams().Int(population_id).Double(vote_weight).Bool(picks_only)));
  if (r.affected() == 0) return PopulationNotFound(population_id);
  return absl::OkStatus();
}

absl::Status WriteBallot(PgConnection& db, const char* table,
                         int64_t session_id, int64_t genome_id,
                         const std::string& user, std::optional<int> value,
                         int64_t now_ms) {
  const bool is_vote = std::string(table) == "votes";
  if (!value.has_value()) {
    return db
        .Query(absl::StrCat("DELETE FROM ", is_vote ? "votes" : "picks",
                            " WHERE genome_id = $1 AND user_name = $2"),
               PgParams().Int(genome_id).Text(user))
        .status();
  }
  if (!is_vote) {
    return db
        .Query(
            "INSERT INTO picks (session_id, genome_id, user_name, "
            "updated_ms) VALUES ($1, $2, $3, $4) "
            "ON CONFLICT (genome_id, user_name) DO UPDATE SET "
            "session_id = $1, updated_ms = $4",
            PgParams().Int(session_id).Int(genome_id).Text(user).Int(now_ms))
        .status();
  }
  return db
      .Query(
          "INSERT INTO votes (session_id, genome_id, user_name, value, "
          "updated_ms) VALUES ($1, $2, $3, $4, $5) "
          "ON CONFLICT (genome_id, user_name) DO UPDATE SET "
          "session_id = $1, value = $4, updated_ms = $5",
          PgParams()
              .Int(session_id)
              .Int(genome_id)
              .Text(user)
              .Int(*value)
              .Int(now_ms))
      .status();
}

absl::StatusOr<std::vector<Ballot>> LoadBallots(PgConnection& db,
                                                int64_t population_id,
                                                int64_t generation) {
  std::map<std::pair<int64_t, std::string>, Ballot> ballots;
  for (const bool picks : {false, true}) {
    EVO_ASSIGN_OR_RETURN(
        const PgResult r,
        db.Query(
            absl::StrCat("SELECT t.genome_id, t.user_name, ",
                         picks ? "0" : "t.value", " FROM ",
                         picks ? "picks" : "votes",
                         " t JOIN genomes g ON g.id = t.genome_id "
                         "WHERE g.population_id = $1 AND g.generation = $2"),
            PgParams().Int(population_id).Int(generation)));
    for (int row = 0; row < r.rows(); ++row) {
      Ballot& b = ballots[{r.Int(row, 0), r.Text(row, 1)}];
      b.genome_id = r.Int(row, 0);
      b.user = r.Text(row, 1);
      if (picks) b.picked = true;
      if (!picks) b.value = static_cast<int>(r.Int(row, 2));
    }
  }
  // The map's order: by genome id, then user name byte by byte.
  std::vector<Ballot> result;
  for (auto& [key, ballot] : ballots) result.push_back(std::move(ballot));
  return result;
}

// --- Session events ----------------------------------------------------------

absl::Status InsertEvent(PgConnection& db, const SessionEvent& e) {
  return db
      .Query(
          "INSERT INTO session_events (session_id, kind, actor, subject, "
          "role, genome_id, value, generation, time_ms) "
          "VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9)",
          PgParams()
              .Int(e.session_id)
              .Int(static_cast<int>(e.kind))
              .Text(e.actor)
              .Text(e.subject)
              .Int(e.role.has_value() ? static_cast<int>(*e.role) : 0)
              .Int(e.genome_id)
              .Int(e.value)
              .Int(e.generation)
              .Int(e.time_ms))
      .status();
}

absl::Status InsertAdvancedEvents(PgConnection& db, int64_t population_id,
                                  int64_t generation, const std::string& actor,
                                  int64_t now_ms) {
  return db
      .Query(
          absl::StrCat("INSERT INTO session_events (session_id, kind, actor, "
                       "subject, role, genome_id, value, generation, time_ms) "
                       "SELECT id, ",
                       static_cast<int>(SessionEventKind::kAdvanced),
                       ", $2, '', 0, 0, 0, $3, $4 FROM sessions "
                       "WHERE population_id = $1 ORDER BY id"),
          PgParams().Int(population_id).Text(actor).Int(generation).Int(now_ms))
      .status();
}

absl::StatusOr<int64_t> LastEventIdIn(PgConnection& db, int64_t session_id) {
  EVO_ASSIGN_OR_RETURN(
      const PgResult r,
      db.Query("SELECT id FROM session_events WHERE session_id = $1 "
               "ORDER BY id DESC LIMIT 1",
               PgParams().Int(session_id)));
  return r.rows() == 0 ? 0 : r.Int(0, 0);
}

absl::StatusOr<std::vector<SessionEvent>> LoadEvents(PgConnection& db,
                                                     int64_t session_id,
                                                     int64_t after_id,
                                                     int limit) {
  EVO_ASSIGN_OR_RETURN(
      const PgResult r,
      db.Query("SELECT id, kind, actor, subject, role, genome_id, value, "
               "generation, time_ms FROM session_events "
               "WHERE session_id = $1 AND id > $2 ORDER BY id LIMIT $3",
               PgParams().Int(session_id).Int(after_id).Int(limit)));
  std::vector<SessionEvent> events;
  for (int row = 0; row < r.rows(); ++row) {
    SessionEvent& e = events.emplace_back();
    e.id = r.Int(row, 0);
    e.session_id = session_id;
    e.kind = static_cast<SessionEventKind>(r.Int(row, 1));
    e.actor = r.Text(row, 2);
    e.subject = r.Text(row, 3);
    if (r.Int(row, 4) != 0) e.role = static_cast<SessionRole>(r.Int(row, 4));
    e.genome_id = r.Int(row, 5);
    e.value = static_cast<int>(r.Int(row, 6));
    e.generation = r.Int(row, 7);
    e.time_ms = r.Int(row, 8);
  }
  return events;
}

absl::Status DeleteMemberRow(PgConnection& db, int64_t session_id,
                             const std::string& user) {
  EVO_ASSIGN_OR_RETURN(const PgResult r,
                       db.Query("DELETE FROM session_members "
                                "WHERE session_id = $1 AND user_name = $2",
                                PgParams().Int(session_id).Text(user)));
  if (r.affected() == 0) {
    return absl::NotFoundError(
        absl::StrCat(user, " is not a member of session ", session_id));
  }
  return absl::OkStatus();
}

absl::Status RecordDeparture(PgConnection& db, int64_t session_id,
                             const std::string& user, const Departure& d,
                             int64_t now_ms) {
  return db
      .Query(
          "INSERT INTO session_departures (session_id, user_name, role, "
          "removed, left_ms) VALUES ($1, $2, $3, $4, $5) "
          "ON CONFLICT (session_id, user_name) DO UPDATE SET role = $3, "
          "removed = $4, left_ms = $5",
          PgParams()
              .Int(session_id)
              .Text(user)
              .Int(static_cast<int>(d.role))
              .Bool(d.removed)
              .Int(now_ms))
      .status();
}

absl::StatusOr<std::optional<Departure>> FindDeparture(
    PgConnection& db, int64_t session_id, const std::string& user) {
  EVO_ASSIGN_OR_RETURN(const PgResult r,
                       db.Query("SELECT role, removed FROM session_departures "
                                "WHERE session_id = $1 AND user_name = $2",
                                PgParams().Int(session_id).Text(user)));
  if (r.rows() == 0) return std::optional<Departure>();
  Departure d;
  d.role = static_cast<SessionRole>(r.Int(0, 0));
  d.removed = r.Bool(0, 1);
  return std::optional<Departure>(d);
}

absl::Status DeleteDeparture(PgConnection& db, int64_t session_id,
                             const std::string& user) {
  return db
      .Query(
          "DELETE FROM session_departures "
          "WHERE session_id = $1 AND user_name = $2",
          PgParams().Int(session_id).Text(user))
      .status();
}

absl::Status SetJoinCode(PgConnection& db, int64_t session_id,
                         const std::string& join_code) {
  EVO_ASSIGN_OR_RETURN(const std::optional<int64_t> taken,
                       FindSessionIdByCode(db, join_code));
  if (taken.has_value() && *taken != session_id) {
    return absl::AlreadyExistsError("the session join_code is in use");
  }
  EVO_ASSIGN_OR_RETURN(
      const PgResult r,
      db.Query("UPDATE sessions SET join_code = $2 WHERE id = $1",
               PgParams().Int(session_id).Text(join_code)));
  if (r.affected() == 0) return SessionNotFound(session_id);
  return absl::OkStatus();
}

absl::Status DeleteSessionRow(PgConnection& db, int64_t session_id) {
  EVO_ASSIGN_OR_RETURN(const PgResult r,
                       db.Query("DELETE FROM sessions WHERE id = $1",
                                PgParams().Int(session_id)));
  if (r.affected() == 0) return SessionNotFound(session_id);
  return absl::OkStatus();
}

absl::StatusOr<std::vector<int64_t>> ListSessionIds(PgConnection& db,
                                                    const std::string& member,
                                                    int64_t after_id,
                                                    int limit) {
  EVO_ASSIGN_OR_RETURN(
      const PgResult r,
      db.Query("SELECT id FROM sessions WHERE id > $1 AND ($2 = '' OR "
               "EXISTS (SELECT 1 FROM session_members m "
               "WHERE m.session_id = sessions.id AND m.user_name = $2)) "
               "ORDER BY id LIMIT $3",
               PgParams().Int(after_id).Text(member).Int(limit)));
  std::vector<int64_t> ids;
  for (int row = 0; row < r.rows(); ++row) ids.push_back(r.Int(row, 0));
  return ids;
}

absl::StatusOr<bool> IsMemberOfPopulation(PgConnection& db,
                                          int64_t population_id,
                                          const std::string& user,
                                          bool breeders_only) {
  EVO_ASSIGN_OR_RETURN(
      const PgResult r,
      db.Query("SELECT 1 FROM sessions t JOIN session_members m "
               "ON m.session_id = t.id "
               "WHERE t.population_id = $1 AND m.user_name = $2 "
               "AND (NOT $3 OR m.role = 1) LIMIT 1",
               PgParams().Int(population_id).Text(user).Bool(breeders_only)));
  return r.rows() > 0;
}

absl::StatusOr<int64_t> CountSessionsOf(PgConnection& db,
                                        int64_t population_id) {
  return db.QueryInt("SELECT COUNT(*) FROM sessions WHERE population_id = $1",
                     PgParams().Int(population_id));
}

absl::Status SetVisibilityRow(PgConnection& db, int64_t population_id,
                              Visibility visibility) {
  EVO_ASSIGN_OR_RETURN(
      const PgResult r,
      db.Query(
          "UPDATE populations SET visibility = $2 WHERE id = $1",
          PgParams().Int(population_id).Int(static_cast<int>(visibility))));
  if (r.affected() == 0) return PopulationNotFound(population_id);
  return absl::OkStatus();
}

// --- The gallery -------------------------------------------------------------

absl::StatusOr<int64_t> InsertGalleryEntry(PgConnection& db, int64_t genome_id,
                                           const std::string& title,
                                           const std::string& publisher,
                                           int64_t now_ms) {
  return db.QueryInt(
      "INSERT INTO gallery (genome_id, title, publisher, publish_time_ms) "
      "VALUES ($1, $2, $3, $4) RETURNING id",
      PgParams().Int(genome_id).Text(title).Text(publisher).Int(now_ms));
}

absl::StatusOr<std::optional<int64_t>> FindGalleryIdByGenome(
    PgConnection& db, int64_t genome_id) {
  EVO_ASSIGN_OR_RETURN(const PgResult r,
                       db.Query("SELECT id FROM gallery WHERE genome_id = $1",
                                PgParams().Int(genome_id)));
  if (r.rows() == 0) return std::optional<int64_t>();
  return std::optional<int64_t>(r.Int(0, 0));
}

absl::StatusOr<std::vector<GalleryEntry>> LoadGallery(
    PgConnection& db, std::optional<int64_t> id, int64_t before_id, int limit,
    const std::string& species) {
  EVO_ASSIGN_OR_RETURN(
      const PgResult r,
      db.Query("SELECT e.id, e.genome_id, e.title, e.publisher, "
               "e.publish_time_ms, p.species FROM gallery e "
               "JOIN genomes g ON g.id = e.genome_id "
               "JOIN populations p ON p.id = g.population_id "
               "WHERE ($1 = 0 OR e.id = $1) AND ($2 = 0 OR e.id < $2) "
               "AND ($3 = '' OR p.species = $3) "
               "ORDER BY e.id DESC LIMIT $4",
               PgParams()
                   .Int(id.value_or(0))
                   .Int(before_id)
                   .Text(species)
                   .Int(limit)));
  std::vector<GalleryEntry> entries;
  for (int row = 0; row < r.rows(); ++row) {
    GalleryEntry& e = entries.emplace_back();
    e.id = r.Int(row, 0);
    e.genome.id = r.Int(row, 1);
    e.title = r.Text(row, 2);
    e.publisher = r.Text(row, 3);
    e.publish_time_ms = r.Int(row, 4);
    e.species = r.Text(row, 5);
  }
  for (GalleryEntry& e : entries) {
    EVO_ASSIGN_OR_RETURN(e.genome, LoadGenome(db, e.genome.id));
  }
  return entries;
}

absl::Status DeleteGalleryRow(PgConnection& db, int64_t id) {
  EVO_ASSIGN_OR_RETURN(
      const PgResult r,
      db.Query("DELETE FROM gallery WHERE id = $1", PgParams().Int(id)));
  if (r.affected() == 0) return GalleryEntryNotFound(id);
  return absl::OkStatus();
}

}  // namespace evo::storage::internal
