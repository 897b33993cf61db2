// The PostgreSQL store's SQL for populations, genomes and users
// (migrations/postgresql/0001_initial.sql). Parameters are $1, $2, ... in the
// order each PgParams adds them.
#include "server/storage/pg_statements.h"

#include <optional>
#include <unordered_map>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "server/base/status_macros.h"

namespace evo::storage::internal {
namespace {

// --- Populations -----------------------------------------------------------

// Every column but id, in the order ReadPopulation and PopulationParams use.
constexpr char kPopulationFields[] =
    "display_name, species, size, seed, "
    "duration_s, frame_rate, steps_per_second, gravity, restitution, "
    "restitution_threshold, friction, linear_damping, angular_damping, "
    "impulse_iterations, muscle_strength, physics_version, muscle_power, "
    "upright_fraction, mutation_rate, mutation_sigma, crossover, "
    "reproduction, selection, tournament_size, elitism, vote_weight, "
    "picks_only, fitness_metric, generation, target_generation, "
    "create_time_ms, owner, visibility, fitness_path, fitness_path_times, "
    "map_elites";
constexpr int kPopulationFieldCount = 36;

std::string SelectPopulations(absl::string_view where) {
  return absl::StrCat("SELECT id, ", kPopulationFields, " FROM populations ",
                      where);
}

absl::StatusOr<PopulationRecord> ReadPopulation(const PgResult& r, int row) {
  PopulationRecord p;
  int c = 0;
  p.id = r.Int(row, c++);
  p.display_name = r.Text(row, c++);
  p.species = r.Text(row, c++);
  p.size = static_cast<int>(r.Int(row, c++));
  p.seed = static_cast<uint64_t>(r.Int(row, c++));
  sim::Settings& t = p.settings;
  t.duration_s = r.Double(row, c++);
  t.frame_rate = r.Double(row, c++);
  t.steps_per_second = static_cast<int>(r.Int(row, c++));
  t.gravity = r.Double(row, c++);
  t.restitution = r.Double(row, c++);
  t.restitution_threshold = r.Double(row, c++);
  t.friction = r.Double(row, c++);
  t.linear_damping = r.Double(row, c++);
  t.angular_damping = r.Double(row, c++);
  t.impulse_iterations = static_cast<int>(r.Int(row, c++));
  t.muscle_strength = r.Double(row, c++);
  t.physics_version = static_cast<int>(r.Int(row, c++));
  t.muscle_power = r.Double(row, c++);
  t.upright_fraction = r.Double(row, c++);
  evolution::BreedingSettings& b = p.breeding;
  b.mutation_rate = r.Double(row, c++);
  b.mutation_sigma = r.Double(row, c++);
  b.crossover = static_cast<evolution::CrossoverMode>(r.Int(row, c++));
  b.reproduction = static_cast<evolution::ReproductionMode>(r.Int(row, c++));
  b.selection = static_cast<evolution::SelectionMode>(r.Int(row, c++));
  b.tournament_size = static_cast<int>(r.Int(row, c++));
  b.elitism = static_cast<int>(r.Int(row, c++));
  b.vote_weight = r.Double(row, c++);
  b.picks_only = r.Bool(row, c++);
  p.fitness = static_cast<FitnessMetric>(r.Int(row, c++));
  p.generation = r.Int(row, c++);
  p.target_generation = r.Int(row, c++);
  p.create_time_ms = r.Int(row, c++);
  p.owner = r.Text(row, c++);
  p.visibility = static_cast<Visibility>(r.Int(row, c++));
  EVO_ASSIGN_OR_RETURN(p.fitness_path.points,
                       DecodeDoubles(r.Text(row, c++), "fitness_path", p.id));
  EVO_ASSIGN_OR_RETURN(
      p.fitness_path.times,
      DecodeDoubles(r.Text(row, c++), "fitness_path_times", p.id));
  EVO_ASSIGN_OR_RETURN(p.map_elites, DecodeMapElites(r.Text(row, c++), p.id));
  return p;
}

PgParams PopulationParams(const PopulationRecord& p) {
  PgParams params;
  params.Text(p.display_name)
      .Text(p.species)
      .Int(p.size)
      .Int(static_cast<int64_t>(p.seed));
  const sim::Settings& t = p.settings;
  params.Double(t.duration_s)
      .Double(t.frame_rate)
      .Int(t.steps_per_second)
      .Double(t.gravity)
      .Double(t.restitution)
      .Double(t.restitution_threshold)
      .Double(t.friction)
      .Double(t.linear_damping)
      .Double(t.angular_damping)
      .Int(t.impulse_iterations)
      .Double(t.muscle_strength)
      .Int(t.physics_version)
      .Double(t.muscle_power)
      .Double(t.upright_fraction);
  const evolution::BreedingSettings& b = p.breeding;
  params.Double(b.mutation_rate)
      .Double(b.mutation_sigma)
      .Int(static_cast<int>(b.crossover))
      .Int(static_cast<int>(b.reproduction))
      .Int(static_cast<int>(b.selection))
      .Int(b.tournament_size)
      .Int(b.elitism)
      .Double(b.vote_weight)
      .Bool(b.picks_only);
  params.Int(static_cast<int>(p.fitness))
      .Int(p.generation)
      .Int(p.target_generation)
      .Int(p.create_time_ms)
      .Text(p.owner)
      .Int(static_cast<int>(p.visibility))
      .Bytes(EncodeGenes(p.fitness_path.points))
      .Bytes(EncodeGenes(p.fitness_path.times))
      .Bytes(EncodeMapElites(p.map_elites));
  return params;
}

std::string InsertPopulationSql() {
  std::string values;
  for (int i = 1; i <= kPopulationFieldCount; ++i) {
    absl::StrAppend(&values, i == 1 ? "" : ", ", "$", i);
  }
  return absl::StrCat("INSERT INTO populations (", kPopulationFields,
                      ") VALUES (", values, ") RETURNING id");
}

// --- Genomes ---------------------------------------------------------------

constexpr char kGenomeColumns[] =
    "id, population_id, generation, idx, genes, origin, seed, creator, state, "
    "fitness, displacement, distance, head_height, upright_displacement, "
    "motor_clock, trace_hash, error, create_time_ms, parents, path_error";

absl::StatusOr<GenomeRecord> ReadGenome(const PgResult& r, int row) {
  GenomeRecord g;
  int c = 0;
  g.id = r.Int(row, c++);
  g.population_id = r.Int(row, c++);
  g.generation = r.Int(row, c++);
  g.index = static_cast<int>(r.Int(row, c++));
  EVO_ASSIGN_OR_RETURN(g.genes, DecodeGenes(r.Text(row, c++), g.id));
  g.origin = static_cast<evolution::Origin>(r.Int(row, c++));
  g.seed = static_cast<uint64_t>(r.Int(row, c++));
  g.creator = r.Text(row, c++);
  g.state = static_cast<GenomeState>(r.Int(row, c++));
  // NULL (not done) reads as 0; a motor clock stored NULL is a failure's.
  g.fitness = r.Double(row, c++);
  g.displacement = r.Double(row, c++);
  g.distance = r.Double(row, c++);
  g.head_height = r.Double(row, c++);
  g.upright_displacement = r.Double(row, c++);
  g.motor_clock = r.Double(row, c++);
  g.trace_hash = static_cast<uint64_t>(r.Int(row, c++));
  g.error = r.Text(row, c++);
  g.create_time_ms = r.Int(row, c++);
  g.parents = r.IntArray(row, c++);
  g.path_error = r.Double(row, c++);
  return g;
}

absl::StatusOr<std::vector<GenomeRecord>> ReadGenomes(const PgResult& r) {
  std::vector<GenomeRecord> genomes;
  genomes.reserve(static_cast<size_t>(r.rows()));
  for (int row = 0; row < r.rows(); ++row) {
    EVO_ASSIGN_OR_RETURN(GenomeRecord genome, ReadGenome(r, row));
    genomes.push_back(std::move(genome));
  }
  return genomes;
}

// ListGenomes' rows, from FROM to the end of WHERE, and its parameters: $1
// population, $2 generation, $3 state, $4 after_id, $5 through_id, $6 limit,
// $7 after_fitness. Every parameter is always sent; the SQL names those its
// filters need (fixed fragments, chosen by which filters are set).
std::string GenomeFilterSql(const GenomeQuery& q) {
  std::string sql = " FROM genomes WHERE population_id = $1";
  if (q.generation.has_value()) absl::StrAppend(&sql, " AND generation = $2");
  if (q.order == GenomeOrder::kById) {
    if (q.state.has_value()) absl::StrAppend(&sql, " AND state = $3");
    absl::StrAppend(&sql, " AND id > $4 AND id <= $5");
    return sql;
  }
  absl::StrAppend(&sql, " AND state = 2 AND id <= $5");
  if (q.after_fitness.has_value()) {
    // (fitness, id) strictly after ($7, $4) in "fitness DESC, id ASC".
    absl::StrAppend(&sql, " AND fitness <= $7 AND (fitness < $7 OR id > $4)");
  }
  return sql;
}

PgParams GenomeQueryParams(const GenomeQuery& q) {
  PgParams params;
  params.Int(q.population_id)
      .Int(q.generation.value_or(0))
      .Int(static_cast<int>(q.state.value_or(GenomeState::kPending)))
      .Int(q.after_id)
      .Int(q.through_id)
      .Int(q.limit)
      .Double(q.after_fitness.value_or(0.0));
  return params;
}

}  // namespace

absl::StatusOr<PopulationRecord> LoadPopulation(PgConnection& db, int64_t id) {
  EVO_ASSIGN_OR_RETURN(
      const PgResult r,
      db.Query(SelectPopulations("WHERE id = $1"), PgParams().Int(id)));
  if (r.rows() == 0) return PopulationNotFound(id);
  return ReadPopulation(r, 0);
}

absl::StatusOr<std::vector<PopulationRecord>> LoadPopulations(
    PgConnection& db, int64_t after_id, int limit, const std::string& viewer) {
  EVO_ASSIGN_OR_RETURN(
      const PgResult r,
      db.Query(SelectPopulations(absl::StrCat(
                   "WHERE id > $1 AND ($3 = '' OR owner = $3 OR owner = '' OR "
                   "visibility = ",
                   static_cast<int>(Visibility::kPublic),
                   " OR (visibility = ", static_cast<int>(Visibility::kMembers),
                   " AND EXISTS (SELECT 1 FROM sessions t "
                   "JOIN session_members m ON m.session_id = t.id "
                   "WHERE t.population_id = populations.id AND "
                   "m.user_name = $3))) ORDER BY id LIMIT $2")),
               PgParams().Int(after_id).Int(limit).Text(viewer)));
  std::vector<PopulationRecord> populations;
  for (int row = 0; row < r.rows(); ++row) {
    EVO_ASSIGN_OR_RETURN(PopulationRecord p, ReadPopulation(r, row));
    populations.push_back(std::move(p));
  }
  return populations;
}

absl::StatusOr<int64_t> InsertPopulation(PgConnection& db,
                                         const PopulationRecord& record) {
  return db.QueryInt(InsertPopulationSql(), PopulationParams(record));
}

absl::Status UpdateProgress(PgConnection& db, int64_t id, int64_t generation,
                            int64_t target_generation) {
  EVO_ASSIGN_OR_RETURN(
      const PgResult r,
      db.Query("UPDATE populations SET generation = $2, "
               "target_generation = $3 WHERE id = $1",
               PgParams().Int(id).Int(generation).Int(target_generation)));
  if (r.affected() == 0) return PopulationNotFound(id);
  return absl::OkStatus();
}

absl::Status DeletePopulationRow(PgConnection& db, int64_t id) {
  // ON DELETE CASCADE removes its genomes, sessions, votes and picks.
  EVO_ASSIGN_OR_RETURN(
      const PgResult r,
      db.Query("DELETE FROM populations WHERE id = $1", PgParams().Int(id)));
  if (r.affected() == 0) return PopulationNotFound(id);
  return absl::OkStatus();
}

// One INSERT ... SELECT over unnest() of column arrays. Ids are drawn in the
// SELECT's order (WITH ORDINALITY, sorted), under the writer lock; each row
// comes back with its index, unique within the generation, which matches it
// to its genome whatever order RETURNING gives.
absl::StatusOr<std::vector<GenomeRecord>> InsertGenomes(
    PgConnection& db, int64_t population_id, int64_t generation,
    const std::vector<int>& indexes, const std::vector<NewGenome>& genomes,
    int64_t create_time_ms) {
  std::vector<GenomeRecord> records(genomes.size());
  if (genomes.empty()) return records;
  std::vector<int64_t> idx, origins, seeds;
  std::vector<std::string> genes, parents, creators;
  std::unordered_map<int, size_t> by_index;
  for (size_t i = 0; i < genomes.size(); ++i) {
    GenomeRecord& g = records[i];
    g = PendingRecord(population_id, generation, indexes[i], genomes[i],
                      create_time_ms);
    by_index[g.index] = i;
    idx.push_back(g.index);
    genes.push_back(EncodeGenes(g.genes));
    origins.push_back(static_cast<int>(g.origin));
    parents.push_back(absl::StrCat("{", absl::StrJoin(g.parents, ","), "}"));
    seeds.push_back(static_cast<int64_t>(g.seed));
    creators.push_back(g.creator);
  }
  EVO_ASSIGN_OR_RETURN(
      const PgResult r,
      db.Query("INSERT INTO genomes (population_id, generation, idx, genes, "
               "origin, parents, seed, creator, state, create_time_ms) "
               "SELECT $1, $2, u.idx, u.genes, u.origin, u.parents::bigint[], "
               "u.seed, u.creator, 0, $3 FROM unnest($4, $5, $6, $7, $8, $9) "
               "WITH ORDINALITY AS u(idx, genes, origin, parents, seed, "
               "creator, n) ORDER BY u.n RETURNING id, idx",
               PgParams()
                   .Int(population_id)
                   .Int(generation)
                   .Int(create_time_ms)
                   .IntArray(idx)
                   .BytesArray(genes)
                   .IntArray(origins)
                   .TextArray(parents)
                   .IntArray(seeds)
                   .TextArray(creators)));
  if (r.rows() != static_cast<int>(genomes.size())) {
    return absl::InternalError(absl::StrCat("postgresql: inserted ", r.rows(),
                                            " genomes of ", genomes.size()));
  }
  for (int row = 0; row < r.rows(); ++row) {
    records[by_index.at(static_cast<int>(r.Int(row, 1)))].id = r.Int(row, 0);
  }
  return records;
}

absl::StatusOr<std::optional<GenomeRecord>> FindGenome(PgConnection& db,
                                                       int64_t id) {
  EVO_ASSIGN_OR_RETURN(const PgResult r,
                       db.Query(absl::StrCat("SELECT ", kGenomeColumns,
                                             " FROM genomes WHERE id = $1"),
                                PgParams().Int(id)));
  if (r.rows() == 0) return std::nullopt;
  EVO_ASSIGN_OR_RETURN(GenomeRecord genome, ReadGenome(r, 0));
  return genome;
}

absl::StatusOr<GenomeRecord> LoadGenome(PgConnection& db, int64_t id) {
  EVO_ASSIGN_OR_RETURN(std::optional<GenomeRecord> genome, FindGenome(db, id));
  if (!genome.has_value()) return GenomeNotFound(id);
  return *std::move(genome);
}

absl::StatusOr<std::vector<GenomeRecord>> QueryGenomes(
    PgConnection& db, const GenomeQuery& query) {
  EVO_ASSIGN_OR_RETURN(
      const PgResult r,
      db.Query(absl::StrCat("SELECT ", kGenomeColumns, GenomeFilterSql(query),
                            query.order == GenomeOrder::kById
                                ? " ORDER BY id LIMIT $6"
                                : " ORDER BY fitness DESC, id LIMIT $6"),
               GenomeQueryParams(query)));
  return ReadGenomes(r);
}

absl::StatusOr<int64_t> CountGenomeRows(PgConnection& db,
                                        const GenomeQuery& query) {
  return db.QueryInt(absl::StrCat("SELECT COUNT(*)", GenomeFilterSql(query)),
                     GenomeQueryParams(query));
}

absl::StatusOr<std::vector<GenomeRecord>> LoadDoneGenomes(PgConnection& db,
                                                          int64_t population_id,
                                                          int64_t generation) {
  EVO_ASSIGN_OR_RETURN(
      const PgResult r,
      db.Query(absl::StrCat("SELECT ", kGenomeColumns,
                            " FROM genomes WHERE population_id = $1 AND "
                            "generation = $2 AND state = 2 ORDER BY id"),
               PgParams().Int(population_id).Int(generation)));
  return ReadGenomes(r);
}

absl::StatusOr<std::vector<GenomeRecord>> LoadUnfinished(PgConnection& db) {
  EVO_ASSIGN_OR_RETURN(
      const PgResult r,
      db.Query(absl::StrCat("SELECT ", kGenomeColumns,
                            " FROM genomes WHERE state < 2 ORDER BY id")));
  return ReadGenomes(r);
}

absl::StatusOr<std::vector<GenomeRecord>> LoadUnfinishedIn(
    PgConnection& db, int64_t population_id) {
  EVO_ASSIGN_OR_RETURN(
      const PgResult r,
      db.Query(absl::StrCat("SELECT ", kGenomeColumns,
                            " FROM genomes WHERE population_id = $1 AND "
                            "state < 2 ORDER BY id"),
               PgParams().Int(population_id)));
  return ReadGenomes(r);
}

absl::StatusOr<int64_t> CountAllUnfinished(PgConnection& db) {
  return db.QueryInt("SELECT COUNT(*) FROM genomes WHERE state < 2");
}

absl::StatusOr<int64_t> CountPopulationsOf(PgConnection& db,
                                           const std::string& owner) {
  return db.QueryInt("SELECT COUNT(*) FROM populations WHERE owner = $1",
                     PgParams().Text(owner));
}

absl::StatusOr<int64_t> CountUnfinishedOfOwner(PgConnection& db,
                                               const std::string& owner) {
  return db.QueryInt(
      "SELECT COUNT(*) FROM genomes WHERE population_id IN "
      "(SELECT id FROM populations WHERE owner = $1) AND state < 2",
      PgParams().Text(owner));
}

absl::StatusOr<int64_t> CountUnfinishedIn(PgConnection& db,
                                          int64_t population_id,
                                          int64_t generation) {
  return db.QueryInt(
      "SELECT COUNT(*) FROM genomes WHERE population_id = $1 "
      "AND generation = $2 AND state < 2",
      PgParams().Int(population_id).Int(generation));
}

absl::StatusOr<int64_t> NextIndex(PgConnection& db, int64_t population_id,
                                  int64_t generation) {
  // ORDER BY ... LIMIT 1, not MAX(idx): a generic plan (and a table without
  // statistics) read every member of the generation for MAX, ~10 ms at
  // 20,000; this is one step down the index.
  EVO_ASSIGN_OR_RETURN(
      const PgResult r,
      db.Query("SELECT idx FROM genomes WHERE population_id = $1 AND "
               "generation = $2 ORDER BY idx DESC LIMIT 1",
               PgParams().Int(population_id).Int(generation)));
  return r.rows() == 0 ? 0 : r.Int(0, 0) + 1;
}

// NULLS FIRST: SQLite's order, which the summaries expect (not done first).
absl::StatusOr<std::vector<GenerationSummary>> SummarizeGenerationRows(
    PgConnection& db, int64_t population_id, int64_t first, int64_t last) {
  EVO_ASSIGN_OR_RETURN(
      const PgResult r,
      db.Query("SELECT generation, id, state, fitness FROM genomes "
               "WHERE population_id = $1 AND generation BETWEEN $2 AND $3 "
               "ORDER BY generation, fitness NULLS FIRST, id DESC",
               PgParams().Int(population_id).Int(first).Int(last)));
  SummaryBuilder builder(first, last);
  for (int row = 0; row < r.rows(); ++row) {
    builder.Add(r.Int(row, 0), r.Int(row, 1), static_cast<int>(r.Int(row, 2)),
                r.Double(row, 3));
  }
  return std::move(builder).Finish();
}

absl::Status SetRunning(PgConnection& db, const std::vector<int64_t>& ids) {
  return db
      .Query("UPDATE genomes SET state = 1 WHERE id = ANY($1) AND state = 0",
             PgParams().IntArray(ids))
      .status();
}

// One UPDATE over unnest() of column arrays: a batch of 32 outcomes is one
// round trip instead of 32. A failed outcome's measures are NULLs.
absl::Status SetOutcomes(PgConnection& db,
                         const std::vector<EvaluationOutcome>& outcomes) {
  if (outcomes.empty()) return absl::OkStatus();
  // The last outcome of each genome (an UPDATE ... FROM would apply any one).
  std::unordered_map<int64_t, size_t> last;
  for (size_t i = 0; i < outcomes.size(); ++i) {
    last[outcomes[i].genome_id] = i;
  }
  std::vector<int64_t> ids, states;
  std::vector<std::optional<int64_t>> hashes;
  std::vector<std::optional<double>> fitness, displacement, distance, head,
      upright, clock, path_error;
  std::vector<std::string> errors;
  for (size_t i = 0; i < outcomes.size(); ++i) {
    const EvaluationOutcome& o = outcomes[i];
    if (last[o.genome_id] != i) continue;
    ids.push_back(o.genome_id);
    states.push_back(o.ok ? kDone : kFailed);
    const auto value = [&o](double v) {
      return o.ok ? std::optional<double>(v) : std::nullopt;
    };
    fitness.push_back(value(o.fitness));
    displacement.push_back(value(o.displacement));
    distance.push_back(value(o.distance));
    head.push_back(value(o.head_height));
    upright.push_back(value(o.upright_displacement));
    clock.push_back(value(o.motor_clock));
    path_error.push_back(value(o.path_error));
    hashes.push_back(
        o.ok ? std::optional<int64_t>(static_cast<int64_t>(o.trace_hash))
             : std::nullopt);
    errors.push_back(o.ok ? "" : o.error);
  }
  return db
      .Query(
          "UPDATE genomes SET state = u.state, fitness = u.fitness, "
          "displacement = u.displacement, distance = u.distance, "
          "head_height = u.head_height, trace_hash = u.trace_hash, "
          "error = u.error, upright_displacement = u.upright, "
          "motor_clock = u.clock, path_error = u.path_error FROM unnest($1, "
          "$2, $3, $4, $5, $6, $7, $8, $9, $10, $11) AS u(id, state, fitness, "
          "displacement, distance, head_height, trace_hash, error, upright, "
          "clock, path_error) "
          "WHERE genomes.id = u.id",
          PgParams()
              .IntArray(ids)
              .IntArray(states)
              .DoubleArray(fitness)
              .DoubleArray(displacement)
              .DoubleArray(distance)
              .DoubleArray(head)
              .NullableIntArray(hashes)
              .TextArray(errors)
              .DoubleArray(upright)
              .DoubleArray(clock)
              .DoubleArray(path_error))
      .status();
}

absl::StatusOr<int64_t> NewestGenomeIdIn(PgConnection& db) {
  // The identity's sequence: never reused, deleted genomes included. Its
  // last_value is 1 with is_called false before the first genome.
  return db.QueryInt(
      "SELECT CASE WHEN is_called THEN last_value ELSE 0 END "
      "FROM genomes_id_seq");
}

absl::StatusOr<int64_t> DatabaseBytes(PgConnection& db) {
  return db.QueryInt("SELECT pg_database_size(current_database())");
}

// --- Users -----------------------------------------------------------------

namespace {

constexpr char kUserColumns[] = "name, token_sha256, created_ms, revoked_ms";

UserRecord ReadUser(const PgResult& r, int row) {
  UserRecord u;
  u.name = r.Text(row, 0);
  u.token_sha256 = r.Text(row, 1);
  u.created_ms = r.Int(row, 2);
  if (!r.IsNull(row, 3)) u.revoked_ms = r.Int(row, 3);
  return u;
}

// The user row where `column` = `value`, or nullopt.
absl::StatusOr<std::optional<UserRecord>> FindUserWhere(
    PgConnection& db, absl::string_view column, const std::string& value) {
  EVO_ASSIGN_OR_RETURN(
      const PgResult r,
      db.Query(absl::StrCat("SELECT ", kUserColumns, " FROM users WHERE ",
                            column, " = $1"),
               PgParams().Text(value)));
  if (r.rows() == 0) return std::optional<UserRecord>();
  return std::optional<UserRecord>(ReadUser(r, 0));
}

}  // namespace

absl::StatusOr<UserRecord> UpsertUser(PgConnection& db, const std::string& name,
                                      const std::string& token_sha256,
                                      int64_t now_ms) {
  EVO_RETURN_IF_ERROR(CheckUserName(name));
  EVO_RETURN_IF_ERROR(CheckTokenHash(token_sha256));
  EVO_ASSIGN_OR_RETURN(const std::optional<UserRecord> existing,
                       FindUserWhere(db, "name", name));
  if (existing.has_value() && !existing->revoked_ms.has_value()) {
    return absl::AlreadyExistsError(
        absl::StrCat("user ", name, " already exists"));
  }
  EVO_ASSIGN_OR_RETURN(const std::optional<UserRecord> same_hash,
                       FindUserWhere(db, "token_sha256", token_sha256));
  if (same_hash.has_value()) {
    return absl::InvalidArgumentError("that token hash is already in use");
  }
  EVO_RETURN_IF_ERROR(
      db.Query("INSERT INTO users (name, token_sha256, created_ms, "
               "revoked_ms) VALUES ($1, $2, $3, NULL) "
               "ON CONFLICT (name) DO UPDATE SET "
               "token_sha256 = EXCLUDED.token_sha256, "
               "created_ms = EXCLUDED.created_ms, revoked_ms = NULL",
               PgParams().Text(name).Text(token_sha256).Int(now_ms))
          .status());
  return UserRecord{name, token_sha256, now_ms, std::nullopt};
}

absl::StatusOr<std::vector<UserRecord>> ListUserRows(PgConnection& db) {
  EVO_ASSIGN_OR_RETURN(const PgResult r,
                       db.Query(absl::StrCat("SELECT ", kUserColumns,
                                             " FROM users ORDER BY name")));
  std::vector<UserRecord> users;
  for (int row = 0; row < r.rows(); ++row) users.push_back(ReadUser(r, row));
  return users;
}

absl::Status RevokeUserRow(PgConnection& db, const std::string& name,
                           int64_t now_ms) {
  EVO_ASSIGN_OR_RETURN(const std::optional<UserRecord> existing,
                       FindUserWhere(db, "name", name));
  if (!existing.has_value()) {
    return absl::NotFoundError(absl::StrCat("user ", name, " does not exist"));
  }
  if (existing->revoked_ms.has_value()) return absl::OkStatus();
  return db
      .Query("UPDATE users SET revoked_ms = $2 WHERE name = $1",
             PgParams().Text(name).Int(now_ms))
      .status();
}

absl::StatusOr<UserRecord> FindUserByHash(PgConnection& db,
                                          const std::string& token_sha256) {
  EVO_ASSIGN_OR_RETURN(const std::optional<UserRecord> user,
                       FindUserWhere(db, "token_sha256", token_sha256));
  if (!user.has_value() || user->revoked_ms.has_value()) {
    return absl::NotFoundError("no valid user has that token");
  }
  return *user;
}
}  // namespace evo::storage::internal
