#include "server/storage/pg_coordination.h"

#include <algorithm>
#include <utility>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "server/base/status_macros.h"

namespace evo::storage::internal {
namespace {

constexpr char kChannel[] = "evo_changes";

// A lease's end: the server's clock plus the lease time ($n, in seconds).
std::string ExpiryFrom(int param) {
  return absl::StrCat("clock_timestamp() + make_interval(secs => $", param,
                      ")");
}

std::vector<int64_t> IdsOf(const PgResult& r) {
  std::vector<int64_t> ids;
  ids.reserve(static_cast<size_t>(r.rows()));
  for (int row = 0; row < r.rows(); ++row) ids.push_back(r.Int(row, 0));
  std::sort(ids.begin(), ids.end());
  return ids;
}

class PgCoordination final : public Coordination {
 public:
  PgCoordination(std::string conninfo, std::string name,
                 absl::Duration lease_time, PgWrite write)
      : conninfo_(std::move(conninfo)),
        name_(std::move(name)),
        lease_time_(lease_time),
        write_(std::move(write)) {}

  const std::string& name() const override { return name_; }
  absl::Duration lease_time() const override { return lease_time_; }

  // Ours when free, expired or ours already; the population must exist
  // (the SELECT inserts nothing for a missing one).
  absl::StatusOr<bool> Claim(int64_t population_id) override {
    EVO_ASSIGN_OR_RETURN(
        const std::vector<int64_t> taken,
        Take(absl::StrCat("SELECT id, $2, ", ExpiryFrom(3),
                          " FROM populations WHERE id = $1"),
             "population_leases.holder = EXCLUDED.holder OR "
             "population_leases.expires_at <= clock_timestamp()",
             PgParams().Int(population_id).Text(name_).Double(Seconds())));
    return !taken.empty();
  }

  // Work: an unfinished genome (genomes_by_state) or a target ahead.
  absl::StatusOr<std::vector<int64_t>> ClaimOrphans() override {
    return Take(
        absl::StrCat(
            "SELECT p.id, $1, ", ExpiryFrom(2),
            " FROM populations p WHERE (p.target_generation > p.generation "
            "OR EXISTS (SELECT 1 FROM genomes g WHERE g.population_id = p.id "
            "AND g.state < 2)) AND NOT EXISTS (SELECT 1 FROM "
            "population_leases l WHERE l.population_id = p.id AND "
            "l.expires_at > clock_timestamp())"),
        "population_leases.expires_at <= clock_timestamp()",
        PgParams().Text(name_).Double(Seconds()));
  }

  absl::StatusOr<std::vector<int64_t>> Renew(
      const std::vector<int64_t>& keep) override {
    std::vector<int64_t> ours;
    EVO_RETURN_IF_ERROR(write_([&](PgConnection& db) -> absl::Status {
      EVO_ASSIGN_OR_RETURN(
          const PgResult r,
          db.Query(absl::StrCat(
                       "WITH released AS (DELETE FROM population_leases WHERE "
                       "holder = $1 AND NOT (population_id = ANY($2))) "
                       "UPDATE population_leases SET expires_at = ",
                       ExpiryFrom(3),
                       " WHERE holder = $1 AND population_id = ANY($2) "
                       "RETURNING population_id"),
                   PgParams().Text(name_).IntArray(keep).Double(Seconds())));
      ours = IdsOf(r);
      return absl::OkStatus();
    }));
    return ours;
  }

  absl::Status ReleaseAll() override {
    // The others hear of it at once (when this commits) rather than at
    // their next orphan claim.
    return write_([&](PgConnection& db) -> absl::Status {
      return db
          .Query(absl::StrCat("WITH gone AS (DELETE FROM population_leases "
                              "WHERE holder = $1 RETURNING population_id) "
                              "SELECT pg_notify('",
                              kChannel,
                              "', population_id::text || ' ' || $1 || ' "
                              "released') FROM gone"),
                 PgParams().Text(name_))
          .status();
    });
  }

  absl::StatusOr<Changes> WaitForChanges(absl::Duration timeout) override {
    Changes changes;
    if (listener_ == nullptr || listener_->Broken()) {
      listener_.reset();
      EVO_ASSIGN_OR_RETURN(std::unique_ptr<PgConnection> listener,
                           PgConnection::Open(conninfo_));
      // A listener that stops reading (its process frozen) keeps every
      // notification since in the server's queue, which is shared by the
      // database cluster and refuses NOTIFY, and so every write here, once
      // full (8 GB by default). So the server ends a listener session idle
      // for a lease; a live one says something every third of a lease.
      EVO_RETURN_IF_ERROR(listener->Exec(absl::StrCat(
          "SET idle_session_timeout = ", absl::ToInt64Milliseconds(lease_time_),
          "; LISTEN ", kChannel)));
      listener_ = std::move(listener);
      last_said_ = absl::Now();
      changes.everything = true;
      return changes;
    }
    if (absl::Now() - last_said_ >= lease_time_ / 3) {
      const absl::Status said = listener_->Exec("SELECT 1");
      if (!said.ok()) {
        listener_.reset();
        return said;
      }
      last_said_ = absl::Now();
    }
    absl::StatusOr<std::vector<std::string>> payloads =
        listener_->WaitForNotifications(timeout);
    if (!payloads.ok()) {
      listener_.reset();
      return payloads.status();
    }
    for (const std::string& payload : *payloads) {
      // "<population id> <coordinator>" (0002_leases.sql), or with
      // " released" (ReleaseAll); ours are skipped.
      const std::vector<std::string> parts = absl::StrSplit(payload, ' ');
      int64_t id = 0;
      if (parts.size() < 2 || parts[1] == name_ ||
          !absl::SimpleAtoi(parts[0], &id)) {
        continue;
      }
      if (parts.size() > 2 && parts[2] == "released") changes.released = true;
      changes.populations.push_back(id);
    }
    std::sort(changes.populations.begin(), changes.populations.end());
    changes.populations.erase(
        std::unique(changes.populations.begin(), changes.populations.end()),
        changes.populations.end());
    return changes;
  }

 private:
  // Inserts the leases `rows` selects (population_id, holder, expires_at),
  // taking an existing one where `takeover` holds; returns those taken, by
  // id.
  absl::StatusOr<std::vector<int64_t>> Take(const std::string& rows,
                                            const char* takeover,
                                            const PgParams& params) {
    std::vector<int64_t> taken;
    EVO_RETURN_IF_ERROR(write_([&](PgConnection& db) -> absl::Status {
      EVO_ASSIGN_OR_RETURN(
          const PgResult r,
          db.Query(absl::StrCat(
                       "INSERT INTO population_leases (population_id, holder, "
                       "expires_at) ",
                       rows,
                       " ON CONFLICT (population_id) DO UPDATE SET holder = "
                       "EXCLUDED.holder, expires_at = EXCLUDED.expires_at "
                       "WHERE ",
                       takeover, " RETURNING population_id"),
                   params));
      taken = IdsOf(r);
      return absl::OkStatus();
    }));
    return taken;
  }

  double Seconds() const { return absl::ToDoubleSeconds(lease_time_); }

  const std::string conninfo_;
  const std::string name_;
  const absl::Duration lease_time_;
  const PgWrite write_;
  // WaitForChanges' thread only: the feed's connection, and when it last ran
  // a statement (the server's idle_session_timeout counts from there).
  std::unique_ptr<PgConnection> listener_;
  absl::Time last_said_;
};

absl::Status NotOurs(int64_t population_id, const std::string& name) {
  return absl::AbortedError(
      absl::StrCat("population ", population_id, "'s lease is not coordinator ",
                   name, "'s: another coordinator drives it now"));
}

}  // namespace

std::unique_ptr<Coordination> NewPgCoordination(std::string conninfo,
                                                std::string name,
                                                absl::Duration lease_time,
                                                PgWrite write) {
  return std::make_unique<PgCoordination>(std::move(conninfo), std::move(name),
                                          lease_time, std::move(write));
}

absl::Status CheckLeaseOf(PgConnection& db, int64_t population_id) {
  if (db.coordinator().empty()) return absl::OkStatus();
  EVO_ASSIGN_OR_RETURN(
      const int64_t ours,
      db.QueryInt("SELECT COUNT(*) FROM population_leases WHERE "
                  "population_id = $1 AND holder = $2",
                  PgParams().Int(population_id).Text(db.coordinator())));
  return ours > 0 ? absl::OkStatus() : NotOurs(population_id, db.coordinator());
}

absl::Status CheckLeaseOfGenomes(PgConnection& db,
                                 const std::vector<int64_t>& genome_ids) {
  if (db.coordinator().empty() || genome_ids.empty()) return absl::OkStatus();
  EVO_ASSIGN_OR_RETURN(
      const PgResult r,
      db.Query("SELECT g.population_id FROM genomes g LEFT JOIN "
               "population_leases l ON l.population_id = g.population_id "
               "WHERE g.id = ANY($1) AND l.holder IS DISTINCT FROM $2 "
               "LIMIT 1",
               PgParams().IntArray(genome_ids).Text(db.coordinator())));
  return r.rows() == 0 ? absl::OkStatus()
                       : NotOurs(r.Int(0, 0), db.coordinator());
}

}  // namespace evo::storage::internal
