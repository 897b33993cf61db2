#include "server/storage/sqlite_store.h"

#include <sqlite3.h>
#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <limits>
#include <mutex>
#include <optional>
#include <thread>
#include <unordered_set>
#include <utility>

#include "absl/functional/function_ref.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "server/base/status_macros.h"
#include "server/storage/batch_writer.h"
#include "server/storage/migrations.h"
#include "server/storage/sqlite_db.h"
#include "server/storage/sqlite_statements.h"
#include "server/storage/sqlite_store_impl.h"

namespace evo::storage {
namespace {

using internal::CheckLimit;
using internal::Connection;
using internal::NotNaN;
using internal::NowMs;

constexpr int kMaxLimit = 10000;

absl::Status CheckPopulation(const PopulationRecord& p) {
  const sim::Settings& s = p.settings;
  const evolution::BreedingSettings& b = p.breeding;
  const std::pair<double, const char*> doubles[] = {
      {s.duration_s, "settings.duration_s"},
      {s.frame_rate, "settings.frame_rate"},
      {s.gravity, "settings.gravity"},
      {s.restitution, "settings.restitution"},
      {s.restitution_threshold, "settings.restitution_threshold"},
      {s.friction, "settings.friction"},
      {s.linear_damping, "settings.linear_damping"},
      {s.angular_damping, "settings.angular_damping"},
      {s.muscle_strength, "settings.muscle_strength"},
      {s.muscle_power, "settings.muscle_power"},
      {s.upright_fraction, "settings.upright_fraction"},
      {b.mutation_rate, "breeding.mutation_rate"},
      {b.mutation_sigma, "breeding.mutation_sigma"},
      {b.vote_weight, "breeding.vote_weight"},
  };
  for (const auto& [value, name] : doubles) {
    EVO_RETURN_IF_ERROR(NotNaN(value, name));
  }
  if (p.visibility != Visibility::kPrivate &&
      p.visibility != Visibility::kPublic &&
      p.visibility != Visibility::kMembers) {
    return absl::InvalidArgumentError(
        absl::StrCat("visibility ", static_cast<int>(p.visibility),
                     " is not private (1), public (2) or members (3)"));
  }
  return absl::OkStatus();
}

// A generation given whole (generation 0, a bred one): indexes >= 0, distinct.
absl::Status CheckIndexes(const std::vector<NewGenome>& genomes) {
  std::unordered_set<int> seen;
  for (const NewGenome& genome : genomes) {
    if (genome.index < 0) {
      return absl::InvalidArgumentError(
          absl::StrCat("genome index ", genome.index, " is negative"));
    }
    if (!seen.insert(genome.index).second) {
      return absl::InvalidArgumentError(absl::StrCat(
          "genome index ", genome.index, " appears twice in one generation"));
    }
  }
  return absl::OkStatus();
}

// NaN cannot be stored (SQLite turns it into NULL). An outcome reporting one is
// stored as a failure saying so, rather than failing the whole call: the genome
// must not stay unfinished.
EvaluationOutcome Storable(const EvaluationOutcome& o) {
  if (!o.ok) return o;
  const std::pair<double, const char*> measures[] = {
      {o.fitness, "fitness"},
      {o.displacement, "displacement"},
      {o.distance, "distance"},
      {o.head_height, "head_height"},
      {o.upright_displacement, "upright_displacement"},
      {o.motor_clock, "motor_clock"},
  };
  for (const auto& [value, name] : measures) {
    if (!std::isnan(value)) continue;
    EvaluationOutcome failed;
    failed.genome_id = o.genome_id;
    failed.error = absl::StrCat("the evaluation's ", name, " is NaN");
    return failed;
  }
  return o;
}

// Inserts `genomes` as members of one generation, created at `now`;
// `next_index` < 0 keeps each genome's own index, otherwise they get
// next_index, next_index + 1, ...
absl::StatusOr<std::vector<GenomeRecord>> InsertGeneration(
    Connection& db, int64_t population_id, int64_t generation,
    const std::vector<NewGenome>& genomes, int64_t next_index, int64_t now) {
  std::vector<GenomeRecord> records;
  records.reserve(genomes.size());
  for (size_t i = 0; i < genomes.size(); ++i) {
    const int index =
        next_index < 0 ? genomes[i].index
                       : static_cast<int>(next_index + static_cast<int64_t>(i));
    EVO_ASSIGN_OR_RETURN(
        GenomeRecord record,
        internal::InsertGenome(db, population_id, generation, index, genomes[i],
                               now));
    records.push_back(std::move(record));
  }
  return records;
}

}  // namespace

namespace internal {

absl::Status CheckLimit(int limit) {
  if (limit < 1 || limit > kMaxLimit) {
    return absl::InvalidArgumentError(
        absl::StrCat("limit ", limit, " is outside [1, ", kMaxLimit, "]"));
  }
  return absl::OkStatus();
}

absl::Status NotNaN(double value, absl::string_view name) {
  if (std::isnan(value)) {
    return absl::InvalidArgumentError(
        absl::StrCat(name, " is NaN, which cannot be stored"));
  }
  return absl::OkStatus();
}

absl::StatusOr<PopulationRecord> SqliteStoreImpl::CreatePopulation(
    const PopulationRecord& population,
    const std::vector<NewGenome>& generation0, const Quota& quota) {
  EVO_RETURN_IF_ERROR(CheckPopulation(population));
  EVO_RETURN_IF_ERROR(CheckIndexes(generation0));
  return Write<PopulationRecord>(
      [&](Connection& db) -> absl::StatusOr<PopulationRecord> {
        EVO_RETURN_IF_ERROR(internal::CheckQuota(
            db, population.owner, quota, generation0.size(),
            /*adding_populations=*/1));
        PopulationRecord record = population;
        record.create_time_ms = NowMs();
        EVO_ASSIGN_OR_RETURN(record.id,
                                     internal::InsertPopulation(db, record));
        EVO_RETURN_IF_ERROR(InsertGeneration(db, record.id, 0,
                                                     generation0, -1,
                                                     record.create_time_ms)
                                        .status());
        return record;
      });
}

absl::StatusOr<PopulationRecord> SqliteStoreImpl::GetPopulation(int64_t id) {
  return Read<PopulationRecord>(
      [&](Connection& db) { return internal::LoadPopulation(db, id); });
}

absl::StatusOr<std::vector<PopulationRecord>> SqliteStoreImpl::ListPopulations(
    int64_t after_id, int limit, const std::string& viewer) {
  EVO_RETURN_IF_ERROR(CheckLimit(limit));
  return Read<std::vector<PopulationRecord>>([&](Connection& db) {
    return internal::LoadPopulations(db, after_id, limit, viewer);
  });
}

absl::Status SqliteStoreImpl::DeletePopulation(int64_t id) {
  return WriteStatus(
      [&](Connection& db) { return internal::DeletePopulationRow(db, id); });
}

absl::StatusOr<PopulationRecord> SqliteStoreImpl::AddTargetGenerations(
    int64_t id, int64_t generations) {
  if (generations < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("cannot add ", generations, " generations"));
  }
  return Write<PopulationRecord>(
      [&](Connection& db) -> absl::StatusOr<PopulationRecord> {
        EVO_ASSIGN_OR_RETURN(PopulationRecord p,
                                     internal::LoadPopulation(db, id));
        const int64_t base = std::max(p.target_generation, p.generation);
        if (generations > std::numeric_limits<int64_t>::max() - base) {
          return absl::InvalidArgumentError(
              absl::StrCat("a target of ", base, " + ", generations,
                           " generations overflows"));
        }
        p.target_generation = base + generations;
        EVO_RETURN_IF_ERROR(internal::UpdateProgress(
            db, id, p.generation, p.target_generation));
        return p;
      });
}

absl::StatusOr<PopulationRecord> SqliteStoreImpl::CancelEvolution(int64_t id) {
  return Write<PopulationRecord>(
      [&](Connection& db) -> absl::StatusOr<PopulationRecord> {
        EVO_ASSIGN_OR_RETURN(PopulationRecord p,
                                     internal::LoadPopulation(db, id));
        p.target_generation = p.generation;
        EVO_RETURN_IF_ERROR(internal::UpdateProgress(
            db, id, p.generation, p.target_generation));
        return p;
      });
}

absl::StatusOr<std::vector<GenomeRecord>> SqliteStoreImpl::AddGenomes(
    int64_t population_id, const std::vector<NewGenome>& genomes,
    const Quota& quota) {
  return Write<std::vector<GenomeRecord>>(
      [&](Connection& db) -> absl::StatusOr<std::vector<GenomeRecord>> {
        EVO_ASSIGN_OR_RETURN(
            const PopulationRecord p,
            internal::LoadPopulation(db, population_id));
        EVO_RETURN_IF_ERROR(internal::CheckQuota(
            db, p.owner, quota, genomes.size(), /*adding_populations=*/0));
        EVO_ASSIGN_OR_RETURN(
            const int64_t next,
            internal::NextIndex(db, population_id, p.generation));
        return InsertGeneration(db, population_id, p.generation, genomes, next,
                                NowMs());
      });
}

absl::StatusOr<GenomeRecord> SqliteStoreImpl::GetGenome(int64_t id) {
  return Read<GenomeRecord>(
      [&](Connection& db) { return internal::LoadGenome(db, id); });
}

absl::StatusOr<std::vector<GenomeRecord>> SqliteStoreImpl::ListGenomes(
    const GenomeQuery& query) {
  EVO_RETURN_IF_ERROR(CheckLimit(query.limit));
  if (query.after_fitness.has_value()) {
    EVO_RETURN_IF_ERROR(NotNaN(*query.after_fitness, "after_fitness"));
  }
  return Read<std::vector<GenomeRecord>>(
      [&](Connection& db) -> absl::StatusOr<std::vector<GenomeRecord>> {
        EVO_RETURN_IF_ERROR(
            internal::LoadPopulation(db, query.population_id).status());
        if (query.order == GenomeOrder::kByFitnessDesc &&
            query.state.has_value() && *query.state != GenomeState::kDone) {
          return std::vector<GenomeRecord>();  // only done genomes have one
        }
        return internal::QueryGenomes(db, query);
      });
}

absl::StatusOr<int64_t> SqliteStoreImpl::CountGenomes(
    const GenomeQuery& query) {
  if (query.after_fitness.has_value()) {
    EVO_RETURN_IF_ERROR(NotNaN(*query.after_fitness, "after_fitness"));
  }
  return Read<int64_t>([&](Connection& db) -> absl::StatusOr<int64_t> {
    EVO_RETURN_IF_ERROR(
        internal::LoadPopulation(db, query.population_id).status());
    if (query.order == GenomeOrder::kByFitnessDesc && query.state.has_value() &&
        *query.state != GenomeState::kDone) {
      return 0;  // as ListGenomes: only done genomes have a fitness
    }
    return internal::CountGenomes(db, query);
  });
}

absl::StatusOr<int64_t> SqliteStoreImpl::NewestGenomeId() {
  // AUTOINCREMENT (migrations/0001): ids are never reused, so the counter in
  // sqlite_sequence is the largest ever assigned, deleted genomes included.
  return Read<int64_t>([](Connection& db) {
    return db.QueryInt(
        "SELECT COALESCE((SELECT seq FROM sqlite_sequence WHERE name = "
        "'genomes'), 0)");
  });
}

absl::StatusOr<GenerationSummary> SqliteStoreImpl::SummarizeGeneration(
    int64_t population_id, int64_t generation) {
  return Read<GenerationSummary>(
      [&](Connection& db) -> absl::StatusOr<GenerationSummary> {
        EVO_ASSIGN_OR_RETURN(
            const PopulationRecord p,
            internal::LoadPopulation(db, population_id));
        if (generation < 0 || generation > p.generation) {
          return absl::NotFoundError(
              absl::StrCat("generation ", generation, " of population ",
                           population_id, " does not exist"));
        }
        EVO_ASSIGN_OR_RETURN(
            std::vector<GenerationSummary> summaries,
            internal::SummarizeGenerations(db, population_id, generation,
                                           generation));
        return summaries.front();
      });
}

absl::StatusOr<std::vector<GenerationSummary>>
SqliteStoreImpl::SummarizeGenerations(int64_t population_id,
                                      int64_t first_generation, int limit) {
  EVO_RETURN_IF_ERROR(CheckLimit(limit));
  if (first_generation < 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "first_generation is ", first_generation, "; it must be >= 0"));
  }
  return Read<std::vector<GenerationSummary>>(
      [&](Connection& db) -> absl::StatusOr<std::vector<GenerationSummary>> {
        EVO_ASSIGN_OR_RETURN(
            const PopulationRecord p,
            internal::LoadPopulation(db, population_id));
        if (first_generation > p.generation) {
          return std::vector<GenerationSummary>();
        }
        const int64_t last =
            std::min(p.generation, first_generation + (limit - 1));
        return internal::SummarizeGenerations(db, population_id,
                                              first_generation, last);
      });
}

absl::StatusOr<std::vector<GenomeRecord>> SqliteStoreImpl::ListUnfinished() {
  return Read<std::vector<GenomeRecord>>(
      [&](Connection& db) { return internal::LoadUnfinished(db); });
}

absl::Status SqliteStoreImpl::MarkRunning(
    const std::vector<int64_t>& genome_ids) {
  if (genome_ids.empty()) return absl::OkStatus();
  return WriteStatusBulk([&](Connection& db) -> absl::Status {
    for (const int64_t id : genome_ids) {
      EVO_RETURN_IF_ERROR(internal::SetRunning(db, id));
    }
    return absl::OkStatus();
  });
}

absl::Status SqliteStoreImpl::RecordOutcomes(
    const std::vector<EvaluationOutcome>& outcomes) {
  if (outcomes.empty()) return absl::OkStatus();
  return WriteStatusBulk([&](Connection& db) -> absl::Status {
    for (const EvaluationOutcome& outcome : outcomes) {
      EVO_RETURN_IF_ERROR(internal::SetOutcome(db, Storable(outcome)));
    }
    return absl::OkStatus();
  });
}

// Inside a write: breeds generation p.generation + 1 from the done genomes of
// p.generation (complete), inserts it and advances the population to it with
// the given target.
absl::StatusOr<std::vector<GenomeRecord>> BreedAndInsert(
    Connection& db, const PopulationRecord& p, int64_t target,
    const Store::Breeder& breed, const std::string& actor) {
  using Genomes = std::vector<GenomeRecord>;
  EVO_ASSIGN_OR_RETURN(
      const Genomes done, internal::LoadDoneGenomes(db, p.id, p.generation));
  EVO_ASSIGN_OR_RETURN(const std::vector<NewGenome> children,
                               breed(p, done));
  EVO_RETURN_IF_ERROR(CheckIndexes(children));
  EVO_ASSIGN_OR_RETURN(
      Genomes inserted,
      InsertGeneration(db, p.id, p.generation + 1, children, -1, NowMs()));
  EVO_RETURN_IF_ERROR(
      internal::UpdateProgress(db, p.id, p.generation + 1, target));
  EVO_RETURN_IF_ERROR(internal::InsertAdvancedEvents(
      db, p.id, p.generation + 1, actor, NowMs()));
  return inserted;
}

absl::StatusOr<std::vector<GenomeRecord>> SqliteStoreImpl::AdvanceGeneration(
    int64_t population_id, int64_t from_generation, const Breeder& breed) {
  using Genomes = std::vector<GenomeRecord>;
  return WriteBulk<Genomes>([&](Connection& db) -> absl::StatusOr<Genomes> {
    EVO_ASSIGN_OR_RETURN(const PopulationRecord p,
                                 internal::LoadPopulation(db, population_id));
    if (p.generation != from_generation ||
        p.target_generation <= from_generation) {
      return Genomes();
    }
    EVO_ASSIGN_OR_RETURN(
        const int64_t unfinished,
        internal::CountUnfinishedIn(db, population_id, from_generation));
    if (unfinished > 0) return Genomes();
    return BreedAndInsert(db, p, p.target_generation, breed, "");
  });
}

absl::StatusOr<std::vector<GenomeRecord>> SqliteStoreImpl::AdvanceNow(
    int64_t population_id, int64_t expected_generation, const Breeder& breed,
    const std::string& actor, const Quota& quota) {
  using Genomes = std::vector<GenomeRecord>;
  return Write<Genomes>([&](Connection& db) -> absl::StatusOr<Genomes> {
    EVO_ASSIGN_OR_RETURN(const PopulationRecord p,
                                 internal::LoadPopulation(db, population_id));
    if (p.generation != expected_generation) {
      return absl::FailedPreconditionError(
          absl::StrCat("the current generation is ", p.generation));
    }
    EVO_ASSIGN_OR_RETURN(
        const int64_t unfinished,
        internal::CountUnfinishedIn(db, population_id, p.generation));
    if (unfinished > 0) {
      return absl::FailedPreconditionError(absl::StrCat(
          "generation ", p.generation, " is still being evaluated"));
    }
    EVO_RETURN_IF_ERROR(internal::CheckQuota(
        db, p.owner, quota, p.size, /*adding_populations=*/0));
    return BreedAndInsert(
        db, p, std::max(p.target_generation, p.generation + 1), breed, actor);
  });
}

absl::StatusOr<std::vector<GenomeRecord>> SqliteStoreImpl::ListAncestors(
    int64_t genome_id, int depth) {
  if (depth < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("ancestor depth ", depth, " is negative"));
  }
  using Genomes = std::vector<GenomeRecord>;
  return Read<Genomes>([&](Connection& db) -> absl::StatusOr<Genomes> {
    EVO_ASSIGN_OR_RETURN(const GenomeRecord genome,
                                 internal::LoadGenome(db, genome_id));
    Genomes ancestors;
    std::unordered_set<int64_t> seen = {genome_id};
    // Appends the parents not seen yet that still exist, in order.
    auto visit = [&](const std::vector<int64_t>& parents) -> absl::Status {
      for (const int64_t id : parents) {
        if (!seen.insert(id).second) continue;
        EVO_ASSIGN_OR_RETURN(std::optional<GenomeRecord> parent,
                                     internal::FindGenome(db, id));
        if (parent.has_value()) ancestors.push_back(*std::move(parent));
      }
      return absl::OkStatus();
    };
    if (depth >= 1) EVO_RETURN_IF_ERROR(visit(genome.parents));
    size_t level_begin = 0;  // ancestors[level_begin, end): the last level
    for (int level = 2; level <= depth; ++level) {
      const size_t level_end = ancestors.size();
      if (level_begin == level_end) break;
      for (size_t i = level_begin; i < level_end; ++i) {
        const std::vector<int64_t> parents = ancestors[i].parents;  // (grows)
        EVO_RETURN_IF_ERROR(visit(parents));
      }
      level_begin = level_end;
    }
    return ancestors;
  });
}

absl::StatusOr<UserRecord> SqliteStoreImpl::AddUser(
    const std::string& name, const std::string& token_sha256) {
  return Write<UserRecord>([&](Connection& db) {
    return internal::UpsertUser(db, name, token_sha256, NowMs());
  });
}

absl::Status SqliteStoreImpl::RevokeUser(const std::string& name) {
  return WriteStatus([&](Connection& db) {
    return internal::RevokeUserRow(db, name, NowMs());
  });
}

absl::StatusOr<UserRecord> SqliteStoreImpl::FindUserByTokenHash(
    const std::string& token_sha256) {
  return Read<UserRecord>([&](Connection& db) {
    return internal::FindUserByHash(db, token_sha256);
  });
}

absl::StatusOr<int64_t> SqliteStoreImpl::CountUnfinished() {
  return Read<int64_t>(
      [&](Connection& db) { return internal::CountAllUnfinished(db); });
}

absl::StatusOr<int64_t> SqliteStoreImpl::CountUnfinishedByOwner(
    const std::string& owner) {
  return Read<int64_t>([&](Connection& db) {
    return internal::CountUnfinishedOfOwner(db, owner);
  });
}

absl::StatusOr<int64_t> SqliteStoreImpl::DatabaseSizeBytes() {
  return Read<int64_t>([&](Connection& db) {
    return db.QueryInt(
        "SELECT page_count * page_size FROM pragma_page_count(), "
        "pragma_page_size()");
  });
}

}  // namespace internal

namespace {

using internal::FileLock;
using internal::SqliteStoreImpl;

absl::Status CheckOptions(const std::string& path,
                          const SqliteStoreOptions& options) {
  if (path.empty() || path == ":memory:" || path.rfind("file:", 0) == 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("the SQLite store needs a file name, not \"", path, "\""));
  }
  if (options.read_connections < 1 || options.read_connections > 64) {
    return absl::InvalidArgumentError(absl::StrCat(
        "read_connections ", options.read_connections, " is outside [1, 64]"));
  }
  if (options.read_cache_mib < 0 || options.read_cache_mib > 4096) {
    return absl::InvalidArgumentError(absl::StrCat(
        "read_cache_mib ", options.read_cache_mib, " is outside [0, 4096]"));
  }
  if (options.max_batch < 1 || options.max_batch > 100000) {
    return absl::InvalidArgumentError(absl::StrCat(
        "max_batch ", options.max_batch, " is outside [1, 100000]"));
  }
  if (options.busy_timeout_ms < 0) {
    return absl::InvalidArgumentError("busy_timeout_ms is negative");
  }
  if (sqlite3_threadsafe() == 0) {
    return absl::FailedPreconditionError("SQLite is built without threads");
  }
  if (sqlite3_libversion_number() < 3037000) {
    return absl::FailedPreconditionError(
        absl::StrCat("SQLite ", sqlite3_libversion(),
                     " is too old: STRICT tables need 3.37"));
  }
  return absl::OkStatus();
}

// PRAGMA quick_check: every page, b-tree and record format (not UNIQUE
// constraints, which would need every index rebuilt), O(size of the file).
// A corrupt page would otherwise be served until some write touched it. Runs
// first, before any PRAGMA that would trip over a damaged schema page.
absl::Status CheckIntegrity(Connection& db, const std::string& path) {
  const auto refuse = [&path](absl::string_view problem) {
    return absl::FailedPreconditionError(
        absl::StrCat("the database ", path, " ", problem,
                     "; restore it from a backup"));
  };
  sqlite3_stmt* check = nullptr;
  int rc = sqlite3_prepare_v2(db.db(), "PRAGMA quick_check(3)", -1, &check,
                              nullptr);
  std::vector<std::string> problems;
  while (rc == SQLITE_OK || rc == SQLITE_ROW) {
    rc = sqlite3_step(check);
    if (rc == SQLITE_ROW) {
      const unsigned char* text = sqlite3_column_text(check, 0);
      problems.emplace_back(text != nullptr ? reinterpret_cast<const char*>(text)
                                            : "");
    }
  }
  sqlite3_finalize(check);
  if ((rc & 0xff) == SQLITE_NOTADB) {
    return refuse("is not an SQLite database (or is encrypted)");
  }
  if (rc != SQLITE_DONE) {
    return refuse(absl::StrCat("is damaged and cannot be checked (",
                               sqlite3_errstr(rc), ")"));
  }
  if (problems.size() == 1 && problems[0] == "ok") return absl::OkStatus();
  return refuse(absl::StrCat("is corrupt (PRAGMA quick_check: ",
                             absl::StrJoin(problems, "; "), ")"));
}

// The writer connection: WAL, synchronous, foreign keys, the schema up to date.
absl::StatusOr<std::unique_ptr<Connection>> OpenWriter(
    const std::string& path, const SqliteStoreOptions& options) {
  EVO_ASSIGN_OR_RETURN(
      std::unique_ptr<Connection> db,
      Connection::Open(path, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE,
                       options.busy_timeout_ms));
  EVO_RETURN_IF_ERROR(CheckIntegrity(*db, path));
  EVO_ASSIGN_OR_RETURN(const std::string mode,
                               db->QueryText("PRAGMA journal_mode = WAL"));
  if (mode != "wal") {
    return absl::InternalError(absl::StrCat(
        "sqlite: ", path, " cannot use WAL (journal_mode is ", mode, ")"));
  }
  EVO_RETURN_IF_ERROR(db->Exec(options.synchronous_full
                                           ? "PRAGMA synchronous = FULL"
                                           : "PRAGMA synchronous = NORMAL"));
  // After a big transaction (a large CreatePopulation or DeletePopulation) the
  // WAL file is cut back to the Checkpointer's limit when it starts over,
  // instead of keeping its peak size.
  EVO_ASSIGN_OR_RETURN(const int64_t page_size,
                               db->QueryInt("PRAGMA page_size"));
  const std::string size_limit =
      absl::StrCat("PRAGMA journal_size_limit = ",
                   internal::Checkpointer::kLimitFrames * (page_size + 24));
  EVO_RETURN_IF_ERROR(db->Exec(size_limit.c_str()));
  // Checkpoints run on the Checkpointer's thread, not inside commits.
  EVO_RETURN_IF_ERROR(db->Exec("PRAGMA wal_autocheckpoint = 0"));
  // The writer may wait for a RESTART checkpoint's write lock: poll for it.
  internal::PollWhenBusy(db->db(), options.busy_timeout_ms);
  EVO_RETURN_IF_ERROR(db->Exec("PRAGMA foreign_keys = ON"));
  EVO_ASSIGN_OR_RETURN(const int64_t foreign_keys,
                               db->QueryInt("PRAGMA foreign_keys"));
  if (foreign_keys != 1) {
    return absl::InternalError("sqlite: foreign keys cannot be enabled");
  }
  const absl::Status migrated =
      internal::ApplyMigrations(*db, internal::EmbeddedMigrations());
  if (!migrated.ok()) {
    return absl::Status(migrated.code(),
                        absl::StrCat(path, ": ", migrated.message()));
  }
  return db;
}

// OpenSqliteStore with the lock already taken.
absl::StatusOr<std::unique_ptr<Store>> OpenLocked(
    std::unique_ptr<FileLock> lock, const std::string& path,
    const SqliteStoreOptions& options) {
  EVO_ASSIGN_OR_RETURN(std::unique_ptr<Connection> writer,
                               OpenWriter(path, options));
  EVO_ASSIGN_OR_RETURN(const int64_t version,
                               internal::SchemaVersion(*writer));
  std::vector<std::unique_ptr<Connection>> readers;
  for (int i = 0; i < options.read_connections; ++i) {
    EVO_ASSIGN_OR_RETURN(
        std::unique_ptr<Connection> reader,
        Connection::Open(path, SQLITE_OPEN_READONLY, options.busy_timeout_ms));
    if (options.read_cache_mib > 0) {
      // A negative cache_size is in KiB.
      const std::string cache = absl::StrCat(
          "PRAGMA cache_size = -", int64_t{options.read_cache_mib} * 1024);
      EVO_RETURN_IF_ERROR(reader->Exec(cache.c_str()));
    }
    readers.push_back(std::move(reader));
  }
  EVO_ASSIGN_OR_RETURN(
      std::unique_ptr<Connection> checkpointer,
      Connection::Open(path, SQLITE_OPEN_READWRITE, options.busy_timeout_ms));
  return std::unique_ptr<Store>(new SqliteStoreImpl(
      std::move(lock), std::move(writer), std::move(readers),
      std::move(checkpointer), options.max_batch, version));
}

constexpr int64_t kUsersSchemaVersion = 2;  // migrations/0002_users.sql

// The admin path while a server holds the store: one plain connection, no
// lock file, no migrations, `work` in one short BEGIN IMMEDIATE transaction.
// WAL lets this second writer commit between the server's transactions; each
// side waits up to busy_timeout for the other's write lock.
absl::Status AdminWrite(const std::string& path,
                        absl::FunctionRef<absl::Status(Connection&)> work) {
  EVO_ASSIGN_OR_RETURN(
      std::unique_ptr<Connection> db,
      Connection::Open(path, SQLITE_OPEN_READWRITE, /*busy_timeout_ms=*/5000));
  EVO_ASSIGN_OR_RETURN(const int64_t version,
                               internal::SchemaVersion(*db));
  if (version < kUsersSchemaVersion) {
    return absl::FailedPreconditionError(absl::StrCat(
        "the database ", path, " is at schema version ", version,
        " and in use by a server that has not migrated it to version ",
        kUsersSchemaVersion, " (users); restart evod with this version"));
  }
  EVO_ASSIGN_OR_RETURN(internal::Transaction transaction,
                       internal::Transaction::Begin(db.get()));
  EVO_RETURN_IF_ERROR(work(*db));  // rolled back by the destructor
  return transaction.Commit();
}

// Runs `with_store` on the full store when no server holds the database, else
// `without` through AdminWrite.
absl::Status Administer(const std::string& path,
                        absl::FunctionRef<absl::Status(Store&)> with_store,
                        absl::FunctionRef<absl::Status(Connection&)> without) {
  const SqliteStoreOptions options{.read_connections = 1};
  EVO_RETURN_IF_ERROR(CheckOptions(path, options));
  EVO_ASSIGN_OR_RETURN(std::unique_ptr<FileLock> lock,
                               FileLock::TryAcquire(path));
  if (lock == nullptr) return AdminWrite(path, without);
  EVO_ASSIGN_OR_RETURN(std::unique_ptr<Store> store,
                               OpenLocked(std::move(lock), path, options));
  return with_store(*store);
}

}  // namespace

absl::StatusOr<std::unique_ptr<Store>> OpenSqliteStore(
    const std::string& path, const SqliteStoreOptions& options) {
  EVO_RETURN_IF_ERROR(CheckOptions(path, options));
  EVO_ASSIGN_OR_RETURN(std::unique_ptr<FileLock> lock,
                               FileLock::Acquire(path));
  return OpenLocked(std::move(lock), path, options);
}

absl::StatusOr<UserRecord> AdminAddUser(const std::string& path,
                                        const std::string& name,
                                        const std::string& token_sha256) {
  absl::StatusOr<UserRecord> user;
  EVO_RETURN_IF_ERROR(Administer(
      path,
      [&](Store& store) {
        user = store.AddUser(name, token_sha256);
        return user.status();
      },
      [&](Connection& db) {
        user = internal::UpsertUser(db, name, token_sha256, NowMs());
        return user.status();
      }));
  return user;
}

absl::Status AdminRevokeUser(const std::string& path, const std::string& name) {
  return Administer(
      path, [&](Store& store) { return store.RevokeUser(name); },
      [&](Connection& db) {
        return internal::RevokeUserRow(db, name, NowMs());
      });
}

absl::StatusOr<std::vector<UserRecord>> AdminListUsers(
    const std::string& path) {
  struct stat info;
  if (::stat(path.c_str(), &info) != 0) {
    return absl::NotFoundError(absl::StrCat("no database at ", path));
  }
  EVO_ASSIGN_OR_RETURN(
      std::unique_ptr<Connection> db,
      Connection::Open(path, SQLITE_OPEN_READONLY, /*busy_timeout_ms=*/5000));
  EVO_ASSIGN_OR_RETURN(const int64_t version,
                               internal::SchemaVersion(*db));
  if (version < kUsersSchemaVersion) return std::vector<UserRecord>();
  return internal::ListUserRows(*db);
}

SqliteStoreStats GetSqliteStoreStats(const Store& store) {
  const auto* sqlite = dynamic_cast<const SqliteStoreImpl*>(&store);
  return sqlite != nullptr ? sqlite->Stats() : SqliteStoreStats();
}

}  // namespace evo::storage
