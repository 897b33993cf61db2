// The SQL of breeding sessions, votes and picks (migrations/0004_sessions.sql).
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
#include "server/storage/sqlite_statements.h"

namespace evo::storage::internal {
namespace {

absl::Status LoadMembers(Connection& db, SessionRecord* session) {
  EVO_ASSIGN_OR_RETURN(
      Statement s, db.Prepare("SELECT user, role FROM session_members "
                              "WHERE session_id = ?1 ORDER BY user"));
  s.BindInt(1, session->id);
  session->members.clear();
  while (true) {
    EVO_ASSIGN_OR_RETURN(const bool row, s.Step());
    if (!row) return absl::OkStatus();
    session->members.push_back({s.Text(0), static_cast<SessionRole>(s.Int(1))});
  }
}

// The votes (or, with `picks`, the picks) on a generation's genomes.
absl::StatusOr<Statement> PrepareGenerationRows(Connection& db,
                                                int64_t population_id,
                                                int64_t generation,
                                                const char* columns,
                                                const char* table) {
  EVO_ASSIGN_OR_RETURN(
      Statement s, db.Prepare(absl::StrCat(
                       "SELECT ", columns, " FROM ", table,
                       " t JOIN genomes g ON g.id = t.genome_id "
                       "WHERE g.population_id = ?1 AND g.generation = ?2 ",
                       "ORDER BY t.genome_id, t.user")));
  s.BindInt(1, population_id);
  s.BindInt(2, generation);
  return s;
}

}  // namespace

absl::StatusOr<int64_t> InsertSession(Connection& db,
                                      const SessionRecord& session) {
  EVO_ASSIGN_OR_RETURN(
      Statement s,
      db.Prepare("INSERT INTO sessions (population_id, owner, join_code, "
                 "vote_weight, picks_only, brood_size, create_time_ms) "
                 "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)"));
  s.BindInt(1, session.population_id);
  s.BindText(2, session.owner);
  s.BindText(3, session.join_code);
  s.BindDouble(4, session.vote_weight);
  s.BindInt(5, session.picks_only ? 1 : 0);
  s.BindInt(6, session.brood_size);
  s.BindInt(7, session.create_time_ms);
  EVO_RETURN_IF_ERROR(s.Run());
  return db.LastInsertRowId();
}

absl::StatusOr<std::optional<int64_t>> FindSessionIdByCode(
    Connection& db, const std::string& join_code) {
  EVO_ASSIGN_OR_RETURN(
      Statement s, db.Prepare("SELECT id FROM sessions WHERE join_code = ?1"));
  s.BindText(1, join_code);
  EVO_ASSIGN_OR_RETURN(const bool row, s.Step());
  if (!row) return std::optional<int64_t>();
  return std::optional<int64_t>(s.Int(0));
}

absl::StatusOr<SessionRecord> LoadSession(Connection& db, int64_t id) {
  EVO_ASSIGN_OR_RETURN(
      Statement s,
      db.Prepare("SELECT id, population_id, owner, join_code, vote_weight, "
                 "picks_only, brood_size, create_time_ms "
                 "FROM sessions WHERE id = ?1"));
  s.BindInt(1, id);
  EVO_ASSIGN_OR_RETURN(const bool row, s.Step());
  if (!row) return SessionNotFound(id);
  SessionRecord session;
  session.id = s.Int(0);
  session.population_id = s.Int(1);
  session.owner = s.Text(2);
  session.join_code = s.Text(3);
  session.vote_weight = s.Double(4);
  session.picks_only = s.Int(5) != 0;
  session.brood_size = static_cast<int>(s.Int(6));
  session.create_time_ms = s.Int(7);
  EVO_RETURN_IF_ERROR(LoadMembers(db, &session));
  return session;
}

absl::Status UpsertMember(Connection& db, int64_t session_id,
                          const SessionMember& member, int64_t now_ms) {
  EVO_ASSIGN_OR_RETURN(
      Statement s,
      db.Prepare("INSERT INTO session_members (session_id, user, role, "
                 "joined_ms) VALUES (?1, ?2, ?3, ?4) "
                 "ON CONFLICT (session_id, user) DO UPDATE SET role = ?3"));
  s.BindInt(1, session_id);
  s.BindText(2, member.user);
  s.BindInt(3, static_cast<int>(member.role));
  s.BindInt(4, now_ms);
  return s.Run();
}

absl::StatusOr<bool> UserExists(Connection& db, const std::string& name) {
  EVO_ASSIGN_OR_RETURN(Statement s,
                               db.Prepare("SELECT 1 FROM users WHERE name = ?1 "
                                          "AND revoked_ms IS NULL"));
  s.BindText(1, name);
  return s.Step();
}

absl::Status SetBreedingMode(Connection& db, int64_t population_id,
                             double vote_weight, bool picks_only) {
  EVO_ASSIGN_OR_RETURN(
      Statement s, db.Prepare("UPDATE populations SET vote_weight = ?2, "
                              "picks_only = ?3 WHERE id = ?1"));
  s.BindInt(1, population_id);
  s.BindDouble(2, vote_weight);
  s.BindInt(3, picks_only ? 1 : 0);
  EVO_RETURN_IF_ERROR(s.Run());
  if (db.Changes() == 0) return PopulationNotFound(population_id);
  return absl::OkStatus();
}

absl::Status WriteBallot(Connection& db, const char* table, int64_t session_id,
                         int64_t genome_id, const std::string& user,
                         std::optional<int> value, int64_t now_ms) {
  const bool is_vote = std::string(table) == "votes";
  EVO_ASSIGN_OR_RETURN(
      Statement s,
      db.Prepare(!value.has_value()
                     ? absl::StrCat("DELETE FROM ", table,
                                    " WHERE genome_id = ?2 AND user = ?3")
                 : is_vote ? "INSERT INTO votes (session_id, genome_id, user, "
                             "value, updated_ms) VALUES (?1, ?2, ?3, ?4, ?5) "
                             "ON CONFLICT (genome_id, user) DO UPDATE SET "
                             "session_id = ?1, value = ?4, updated_ms = ?5"
                           : "INSERT INTO picks (session_id, genome_id, user, "
                             "updated_ms) VALUES (?1, ?2, ?3, ?5) "
                             "ON CONFLICT (genome_id, user) DO UPDATE SET "
                             "session_id = ?1, updated_ms = ?5"));
  if (value.has_value()) s.BindInt(1, session_id);
  s.BindInt(2, genome_id);
  s.BindText(3, user);
  if (value.has_value()) {
    if (is_vote) s.BindInt(4, *value);
    s.BindInt(5, now_ms);
  }
  return s.Run();
}

absl::StatusOr<std::vector<Ballot>> LoadBallots(Connection& db,
                                                int64_t population_id,
                                                int64_t generation) {
  std::map<std::pair<int64_t, std::string>, Ballot> ballots;
  for (const bool picks : {false, true}) {
    EVO_ASSIGN_OR_RETURN(
        Statement s,
        PrepareGenerationRows(
            db, population_id, generation,
            picks ? "t.genome_id, t.user, 0" : "t.genome_id, t.user, t.value",
            picks ? "picks" : "votes"));
    while (true) {
      EVO_ASSIGN_OR_RETURN(const bool row, s.Step());
      if (!row) break;
      Ballot& b = ballots[{s.Int(0), s.Text(1)}];
      b.genome_id = s.Int(0);
      b.user = s.Text(1);
      if (picks) b.picked = true;
      if (!picks) b.value = static_cast<int>(s.Int(2));
    }
  }
  std::vector<Ballot> result;
  for (auto& [key, ballot] : ballots) result.push_back(std::move(ballot));
  return result;
}

}  // namespace evo::storage::internal

namespace evo::storage::internal {

// --- Session events (migrations/0005_sharing.sql) --------------------------

absl::Status InsertEvent(Connection& db, const SessionEvent& e) {
  EVO_ASSIGN_OR_RETURN(
      Statement s,
      db.Prepare("INSERT INTO session_events (session_id, kind, actor, "
                 "subject, role, genome_id, value, generation, time_ms) "
                 "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9)"));
  s.BindInt(1, e.session_id);
  s.BindInt(2, static_cast<int>(e.kind));
  s.BindText(3, e.actor);
  s.BindText(4, e.subject);
  s.BindInt(5, e.role.has_value() ? static_cast<int>(*e.role) : 0);
  s.BindInt(6, e.genome_id);
  s.BindInt(7, e.value);
  s.BindInt(8, e.generation);
  s.BindInt(9, e.time_ms);
  return s.Run();
}

absl::Status InsertAdvancedEvents(Connection& db, int64_t population_id,
                                  int64_t generation, const std::string& actor,
                                  int64_t now_ms) {
  EVO_ASSIGN_OR_RETURN(
      Statement s,
      db.Prepare(absl::StrCat(
          "INSERT INTO session_events (session_id, kind, actor, subject, "
          "role, genome_id, value, generation, time_ms) "
          "SELECT id, ",
          static_cast<int>(SessionEventKind::kAdvanced),
          ", ?2, '', 0, 0, 0, ?3, ?4 FROM sessions WHERE population_id = ?1 "
          "ORDER BY id")));
  s.BindInt(1, population_id);
  s.BindText(2, actor);
  s.BindInt(3, generation);
  s.BindInt(4, now_ms);
  return s.Run();
}

absl::StatusOr<int64_t> LastEventIdIn(Connection& db, int64_t session_id) {
  EVO_ASSIGN_OR_RETURN(Statement s,
                       db.Prepare("SELECT COALESCE(MAX(id), 0) FROM "
                                  "session_events WHERE session_id = ?1"));
  s.BindInt(1, session_id);
  EVO_ASSIGN_OR_RETURN(const bool row, s.Step());
  return row ? s.Int(0) : 0;
}

absl::StatusOr<std::vector<SessionEvent>> LoadEvents(Connection& db,
                                                     int64_t session_id,
                                                     int64_t after_id,
                                                     int limit) {
  EVO_ASSIGN_OR_RETURN(
      Statement s,
      db.Prepare("SELECT id, kind, actor, subject, role, genome_id, value, "
                 "generation, time_ms FROM session_events "
                 "WHERE session_id = ?1 AND id > ?2 ORDER BY id LIMIT ?3"));
  s.BindInt(1, session_id);
  s.BindInt(2, after_id);
  s.BindInt(3, limit);
  std::vector<SessionEvent> events;
  while (true) {
    EVO_ASSIGN_OR_RETURN(const bool row, s.Step());
    if (!row) return events;
    SessionEvent& e = events.emplace_back();
    e.id = s.Int(0);
    e.session_id = session_id;
    e.kind = static_cast<SessionEventKind>(s.Int(1));
    e.actor = s.Text(2);
    e.subject = s.Text(3);
    if (s.Int(4) != 0) e.role = static_cast<SessionRole>(s.Int(4));
    e.genome_id = s.Int(5);
    e.value = static_cast<int>(s.Int(6));
    e.generation = s.Int(7);
    e.time_ms = s.Int(8);
  }
}

absl::Status DeleteMemberRow(Connection& db, int64_t session_id,
                             const std::string& user) {
  EVO_ASSIGN_OR_RETURN(
      Statement s, db.Prepare("DELETE FROM session_members "
                              "WHERE session_id = ?1 AND user = ?2"));
  s.BindInt(1, session_id);
  s.BindText(2, user);
  EVO_RETURN_IF_ERROR(s.Run());
  if (db.Changes() == 0) {
    return absl::NotFoundError(
        absl::StrCat(user, " is not a member of session ", session_id));
  }
  return absl::OkStatus();
}

absl::Status RecordDeparture(Connection& db, int64_t session_id,
                             const std::string& user, const Departure& d,
                             int64_t now_ms) {
  EVO_ASSIGN_OR_RETURN(
      Statement s,
      db.Prepare("INSERT OR REPLACE INTO session_departures (session_id, "
                 "user, role, removed, left_ms) VALUES (?1, ?2, ?3, ?4, ?5)"));
  s.BindInt(1, session_id);
  s.BindText(2, user);
  s.BindInt(3, static_cast<int>(d.role));
  s.BindInt(4, d.removed ? 1 : 0);
  s.BindInt(5, now_ms);
  return s.Run();
}

absl::StatusOr<std::optional<Departure>> FindDeparture(
    Connection& db, int64_t session_id, const std::string& user) {
  EVO_ASSIGN_OR_RETURN(
      Statement s, db.Prepare("SELECT role, removed FROM session_departures "
                              "WHERE session_id = ?1 AND user = ?2"));
  s.BindInt(1, session_id);
  s.BindText(2, user);
  EVO_ASSIGN_OR_RETURN(const bool found, s.Step());
  if (!found) return std::optional<Departure>();
  Departure d;
  d.role = static_cast<SessionRole>(s.Int(0));
  d.removed = s.Int(1) != 0;
  return std::optional<Departure>(d);
}

absl::Status DeleteDeparture(Connection& db, int64_t session_id,
                             const std::string& user) {
  EVO_ASSIGN_OR_RETURN(
      Statement s, db.Prepare("DELETE FROM session_departures "
                              "WHERE session_id = ?1 AND user = ?2"));
  s.BindInt(1, session_id);
  s.BindText(2, user);
  return s.Run();
}

absl::Status SetJoinCode(Connection& db, int64_t session_id,
                         const std::string& join_code) {
  EVO_ASSIGN_OR_RETURN(const std::optional<int64_t> taken,
                               FindSessionIdByCode(db, join_code));
  if (taken.has_value() && *taken != session_id) {
    return absl::AlreadyExistsError("the session join_code is in use");
  }
  EVO_ASSIGN_OR_RETURN(
      Statement s, db.Prepare("UPDATE sessions SET join_code = ?2 WHERE id = ?1"));
  s.BindInt(1, session_id);
  s.BindText(2, join_code);
  EVO_RETURN_IF_ERROR(s.Run());
  if (db.Changes() == 0) return SessionNotFound(session_id);
  return absl::OkStatus();
}

absl::Status DeleteSessionRow(Connection& db, int64_t session_id) {
  EVO_ASSIGN_OR_RETURN(
      Statement s, db.Prepare("DELETE FROM sessions WHERE id = ?1"));
  s.BindInt(1, session_id);
  EVO_RETURN_IF_ERROR(s.Run());
  if (db.Changes() == 0) return SessionNotFound(session_id);
  return absl::OkStatus();
}

absl::StatusOr<std::vector<int64_t>> ListSessionIds(Connection& db,
                                                    const std::string& member,
                                                    int64_t after_id,
                                                    int limit) {
  EVO_ASSIGN_OR_RETURN(
      Statement s,
      db.Prepare("SELECT id FROM sessions WHERE id > ?1 AND (?2 = '' OR "
                 "EXISTS (SELECT 1 FROM session_members m "
                 "WHERE m.session_id = sessions.id AND m.user = ?2)) "
                 "ORDER BY id LIMIT ?3"));
  s.BindInt(1, after_id);
  s.BindText(2, member);
  s.BindInt(3, limit);
  std::vector<int64_t> ids;
  while (true) {
    EVO_ASSIGN_OR_RETURN(const bool row, s.Step());
    if (!row) return ids;
    ids.push_back(s.Int(0));
  }
}

absl::StatusOr<bool> IsMemberOfPopulation(Connection& db, int64_t population_id,
                                          const std::string& user,
                                          bool breeders_only) {
  EVO_ASSIGN_OR_RETURN(
      Statement s,
      db.Prepare("SELECT 1 FROM sessions t JOIN session_members m "
                 "ON m.session_id = t.id "
                 "WHERE t.population_id = ?1 AND m.user = ?2 "
                 "AND (?3 = 0 OR m.role = 1) LIMIT 1"));
  s.BindInt(1, population_id);
  s.BindText(2, user);
  s.BindInt(3, breeders_only ? 1 : 0);
  return s.Step();
}

absl::StatusOr<int64_t> CountSessionsOf(Connection& db, int64_t population_id) {
  EVO_ASSIGN_OR_RETURN(
      Statement s,
      db.Prepare("SELECT COUNT(*) FROM sessions WHERE population_id = ?1"));
  s.BindInt(1, population_id);
  EVO_ASSIGN_OR_RETURN(const bool row, s.Step());
  return row ? s.Int(0) : 0;
}

absl::Status SetVisibilityRow(Connection& db, int64_t population_id,
                              Visibility visibility) {
  const bool members = visibility == Visibility::kMembers;
  EVO_ASSIGN_OR_RETURN(
      Statement s, db.Prepare("UPDATE populations SET visibility = ?2, "
                              "members_read = ?3 WHERE id = ?1"));
  s.BindInt(1, population_id);
  s.BindInt(2, static_cast<int>(members ? Visibility::kPrivate : visibility));
  s.BindInt(3, members ? 1 : 0);
  EVO_RETURN_IF_ERROR(s.Run());
  if (db.Changes() == 0) return PopulationNotFound(population_id);
  return absl::OkStatus();
}

// --- The gallery -------------------------------------------------------------

absl::StatusOr<int64_t> InsertGalleryEntry(Connection& db, int64_t genome_id,
                                           const std::string& title,
                                           const std::string& publisher,
                                           int64_t now_ms) {
  EVO_ASSIGN_OR_RETURN(
      Statement s,
      db.Prepare("INSERT INTO gallery (genome_id, title, publisher, "
                 "publish_time_ms) VALUES (?1, ?2, ?3, ?4)"));
  s.BindInt(1, genome_id);
  s.BindText(2, title);
  s.BindText(3, publisher);
  s.BindInt(4, now_ms);
  EVO_RETURN_IF_ERROR(s.Run());
  return db.LastInsertRowId();
}

absl::StatusOr<std::optional<int64_t>> FindGalleryIdByGenome(
    Connection& db, int64_t genome_id) {
  EVO_ASSIGN_OR_RETURN(
      Statement s, db.Prepare("SELECT id FROM gallery WHERE genome_id = ?1"));
  s.BindInt(1, genome_id);
  EVO_ASSIGN_OR_RETURN(const bool row, s.Step());
  if (!row) return std::optional<int64_t>();
  return std::optional<int64_t>(s.Int(0));
}

absl::StatusOr<std::vector<GalleryEntry>> LoadGallery(
    Connection& db, std::optional<int64_t> id, int64_t before_id, int limit,
    const std::string& species) {
  EVO_ASSIGN_OR_RETURN(
      Statement s,
      db.Prepare("SELECT e.id, e.genome_id, e.title, e.publisher, "
                 "e.publish_time_ms, p.species FROM gallery e "
                 "JOIN genomes g ON g.id = e.genome_id "
                 "JOIN populations p ON p.id = g.population_id "
                 "WHERE (?1 = 0 OR e.id = ?1) AND (?2 = 0 OR e.id < ?2) "
                 "AND (?3 = '' OR p.species = ?3) "
                 "ORDER BY e.id DESC LIMIT ?4"));
  s.BindInt(1, id.value_or(0));
  s.BindInt(2, before_id);
  s.BindText(3, species);
  s.BindInt(4, limit);
  std::vector<GalleryEntry> entries;
  while (true) {
    EVO_ASSIGN_OR_RETURN(const bool row, s.Step());
    if (!row) break;
    GalleryEntry& e = entries.emplace_back();
    e.id = s.Int(0);
    e.genome.id = s.Int(1);
    e.title = s.Text(2);
    e.publisher = s.Text(3);
    e.publish_time_ms = s.Int(4);
    e.species = s.Text(5);
  }
  for (GalleryEntry& e : entries) {
    EVO_ASSIGN_OR_RETURN(e.genome, LoadGenome(db, e.genome.id));
  }
  return entries;
}

absl::Status DeleteGalleryRow(Connection& db, int64_t id) {
  EVO_ASSIGN_OR_RETURN(Statement s,
                               db.Prepare("DELETE FROM gallery WHERE id = ?1"));
  s.BindInt(1, id);
  EVO_RETURN_IF_ERROR(s.Run());
  if (db.Changes() == 0) return GalleryEntryNotFound(id);
  return absl::OkStatus();
}

}  // namespace evo::storage::internal
