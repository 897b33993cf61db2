#include "server/storage/sqlite_statements.h"

#include <algorithm>
#include <bit>
#include <utility>

#include "absl/strings/str_cat.h"
#include "server/base/status_macros.h"

namespace evo::storage::internal {
namespace {

// --- Populations -----------------------------------------------------------

// Every column but id, in the order ReadPopulation and BindPopulation use.
constexpr char kPopulationFields[] =
    "display_name, species, size, seed, "
    "duration_s, frame_rate, steps_per_second, gravity, restitution, "
    "restitution_threshold, friction, linear_damping, angular_damping, "
    "impulse_iterations, muscle_strength, physics_version, muscle_power, "
    "upright_fraction, mutation_rate, mutation_sigma, crossover, reproduction, "
    "selection, "
    "tournament_size, elitism, vote_weight, picks_only, "
    "fitness_metric, generation, target_generation, create_time_ms, owner, "
    "visibility, members_read, fitness_path, fitness_path_times, map_elites";
constexpr int kPopulationFieldCount = 37;

std::string SelectPopulations(absl::string_view where) {
  return absl::StrCat("SELECT id, ", kPopulationFields, " FROM populations ",
                      where);
}

absl::StatusOr<PopulationRecord> ReadPopulation(const Statement& s) {
  PopulationRecord p;
  int c = 0;
  p.id = s.Int(c++);
  p.display_name = s.Text(c++);
  p.species = s.Text(c++);
  p.size = static_cast<int>(s.Int(c++));
  p.seed = static_cast<uint64_t>(s.Int(c++));
  sim::Settings& t = p.settings;
  t.duration_s = s.Double(c++);
  t.frame_rate = s.Double(c++);
  t.steps_per_second = static_cast<int>(s.Int(c++));
  t.gravity = s.Double(c++);
  t.restitution = s.Double(c++);
  t.restitution_threshold = s.Double(c++);
  t.friction = s.Double(c++);
  t.linear_damping = s.Double(c++);
  t.angular_damping = s.Double(c++);
  t.impulse_iterations = static_cast<int>(s.Int(c++));
  t.muscle_strength = s.Double(c++);
  t.physics_version = static_cast<int>(s.Int(c++));
  t.muscle_power = s.Double(c++);
  t.upright_fraction = s.Double(c++);
  evolution::BreedingSettings& b = p.breeding;
  b.mutation_rate = s.Double(c++);
  b.mutation_sigma = s.Double(c++);
  b.crossover = static_cast<evolution::CrossoverMode>(s.Int(c++));
  b.reproduction = static_cast<evolution::ReproductionMode>(s.Int(c++));
  b.selection = static_cast<evolution::SelectionMode>(s.Int(c++));
  b.tournament_size = static_cast<int>(s.Int(c++));
  b.elitism = static_cast<int>(s.Int(c++));
  b.vote_weight = s.Double(c++);
  b.picks_only = s.Int(c++) != 0;
  p.fitness = static_cast<FitnessMetric>(s.Int(c++));
  p.generation = s.Int(c++);
  p.target_generation = s.Int(c++);
  p.create_time_ms = s.Int(c++);
  p.owner = s.Text(c++);
  // kMembers is stored as private plus members_read (migrations/0005).
  p.visibility = static_cast<Visibility>(s.Int(c++));
  if (s.Int(c++) != 0 && p.visibility == Visibility::kPrivate) {
    p.visibility = Visibility::kMembers;
  }
  EVO_ASSIGN_OR_RETURN(p.fitness_path.points,
                       DecodeDoubles(s.Blob(c++), "fitness_path", p.id));
  EVO_ASSIGN_OR_RETURN(p.fitness_path.times,
                       DecodeDoubles(s.Blob(c++), "fitness_path_times", p.id));
  EVO_ASSIGN_OR_RETURN(p.map_elites, DecodeMapElites(s.Blob(c++), p.id));
  return p;
}

void BindPopulation(const PopulationRecord& p, Statement* s) {
  int c = 1;
  s->BindText(c++, p.display_name);
  s->BindText(c++, p.species);
  s->BindInt(c++, p.size);
  s->BindInt(c++, static_cast<int64_t>(p.seed));
  const sim::Settings& t = p.settings;
  s->BindDouble(c++, t.duration_s);
  s->BindDouble(c++, t.frame_rate);
  s->BindInt(c++, t.steps_per_second);
  s->BindDouble(c++, t.gravity);
  s->BindDouble(c++, t.restitution);
  s->BindDouble(c++, t.restitution_threshold);
  s->BindDouble(c++, t.friction);
  s->BindDouble(c++, t.linear_damping);
  s->BindDouble(c++, t.angular_damping);
  s->BindInt(c++, t.impulse_iterations);
  s->BindDouble(c++, t.muscle_strength);
  s->BindInt(c++, t.physics_version);
  s->BindDouble(c++, t.muscle_power);
  s->BindDouble(c++, t.upright_fraction);
  const evolution::BreedingSettings& b = p.breeding;
  s->BindDouble(c++, b.mutation_rate);
  s->BindDouble(c++, b.mutation_sigma);
  s->BindInt(c++, static_cast<int>(b.crossover));
  s->BindInt(c++, static_cast<int>(b.reproduction));
  s->BindInt(c++, static_cast<int>(b.selection));
  s->BindInt(c++, b.tournament_size);
  s->BindInt(c++, b.elitism);
  s->BindDouble(c++, b.vote_weight);
  s->BindInt(c++, b.picks_only ? 1 : 0);
  s->BindInt(c++, static_cast<int>(p.fitness));
  s->BindInt(c++, p.generation);
  s->BindInt(c++, p.target_generation);
  s->BindInt(c++, p.create_time_ms);
  s->BindText(c++, p.owner);
  const bool members = p.visibility == Visibility::kMembers;
  s->BindInt(c++,
             static_cast<int>(members ? Visibility::kPrivate : p.visibility));
  s->BindInt(c++, members ? 1 : 0);
  s->BindBlob(c++, EncodeGenes(p.fitness_path.points));
  s->BindBlob(c++, EncodeGenes(p.fitness_path.times));
  s->BindBlob(c++, EncodeMapElites(p.map_elites));
}

std::string InsertPopulationSql() {
  std::string values;
  for (int i = 1; i <= kPopulationFieldCount; ++i) {
    absl::StrAppend(&values, i == 1 ? "" : ", ", "?", i);
  }
  return absl::StrCat("INSERT INTO populations (", kPopulationFields,
                      ") VALUES (", values, ")");
}

// --- Genomes ---------------------------------------------------------------

constexpr char kGenomeColumns[] =
    "id, population_id, generation, idx, genes, origin, seed, creator, state, "
    "fitness, displacement, distance, head_height, upright_displacement, "
    "motor_clock, trace_hash, error, create_time_ms, path_error";

// A genome row (kGenomeColumns), without its parents.
absl::StatusOr<GenomeRecord> ReadGenome(const Statement& s) {
  GenomeRecord g;
  int c = 0;
  g.id = s.Int(c++);
  g.population_id = s.Int(c++);
  g.generation = s.Int(c++);
  g.index = static_cast<int>(s.Int(c++));
  EVO_ASSIGN_OR_RETURN(g.genes, DecodeGenes(s.Blob(c++), g.id));
  g.origin = static_cast<evolution::Origin>(s.Int(c++));
  g.seed = static_cast<uint64_t>(s.Int(c++));
  g.creator = s.Text(c++);
  g.state = static_cast<GenomeState>(s.Int(c++));
  // NULL (not done) reads as 0.
  g.fitness = s.Double(c++);
  g.displacement = s.Double(c++);
  g.distance = s.Double(c++);
  g.head_height = s.Double(c++);
  g.upright_displacement = s.Double(c++);
  g.motor_clock = s.Double(c++);
  g.trace_hash = static_cast<uint64_t>(s.Int(c++));
  g.error = s.Text(c++);
  g.create_time_ms = s.Int(c++);
  g.path_error = s.Double(c++);
  return g;
}

absl::Status LoadParents(Connection& db, GenomeRecord* genome) {
  EVO_ASSIGN_OR_RETURN(
      Statement s, db.Prepare("SELECT parent_id FROM genome_parents "
                              "WHERE genome_id = ?1 ORDER BY position"));
  s.BindInt(1, genome->id);
  genome->parents.clear();
  while (true) {
    EVO_ASSIGN_OR_RETURN(const bool row, s.Step());
    if (!row) return absl::OkStatus();
    genome->parents.push_back(s.Int(0));
  }
}

// Every row of `s` (which selects kGenomeColumns), with parents.
absl::StatusOr<std::vector<GenomeRecord>> ReadGenomes(Connection& db,
                                                      Statement& s) {
  std::vector<GenomeRecord> genomes;
  while (true) {
    EVO_ASSIGN_OR_RETURN(const bool row, s.Step());
    if (!row) break;
    EVO_ASSIGN_OR_RETURN(GenomeRecord genome, ReadGenome(s));
    genomes.push_back(std::move(genome));
  }
  for (GenomeRecord& genome : genomes) {
    EVO_RETURN_IF_ERROR(LoadParents(db, &genome));
  }
  return genomes;
}

// ListGenomes' rows, from FROM to the end of WHERE: fixed fragments only,
// chosen by which filters are set; the values are parameters ?1 population,
// ?2 generation, ?3 state, ?4 after_id, ?5 after_fitness, ?7 through_id.
std::string GenomeFilterSql(const GenomeQuery& q) {
  std::string sql = " FROM genomes";
  if (q.generation.has_value()) {
    absl::StrAppend(&sql, " INDEXED BY genomes_by_generation");
  }
  absl::StrAppend(&sql, " WHERE population_id = ?1");
  if (q.generation.has_value()) absl::StrAppend(&sql, " AND generation = ?2");
  if (q.order == GenomeOrder::kById) {
    if (q.state.has_value()) absl::StrAppend(&sql, " AND state = ?3");
    absl::StrAppend(&sql, " AND id > ?4 AND id <= ?7");
    return sql;
  }
  // The literal "state = 2" lets SQLite use the partial index
  // genomes_by_fitness. "+id" keeps the bound a filter: as a range on id it
  // would draw SQLite to genomes_by_state and a sort of every done genome.
  absl::StrAppend(&sql, " AND state = 2 AND +id <= ?7");
  if (q.after_fitness.has_value()) {
    // (fitness, id) strictly after (?5, ?4) in "fitness DESC, id ASC". The
    // first term is a range on the index; the second only sorts out the ties.
    absl::StrAppend(&sql, " AND fitness <= ?5 AND (fitness < ?5 OR id > ?4)");
  }
  return sql;
}

// The query's parameters (those its SQL does not use are ignored).
void BindGenomeQuery(const GenomeQuery& query, Statement* s) {
  s->BindInt(1, query.population_id);
  if (query.generation.has_value()) s->BindInt(2, *query.generation);
  if (query.order == GenomeOrder::kById) {
    if (query.state.has_value()) s->BindInt(3, static_cast<int>(*query.state));
    s->BindInt(4, query.after_id);
  } else if (query.after_fitness.has_value()) {
    s->BindInt(4, query.after_id);
    s->BindDouble(5, *query.after_fitness);
  }
  s->BindInt(7, query.through_id);
}

}  // namespace

// ListGenomes' SQL: the rows in the query's order, at most ?6 of them.
std::string ListGenomesSql(const GenomeQuery& q) {
  return absl::StrCat("SELECT ", kGenomeColumns, GenomeFilterSql(q),
                      q.order == GenomeOrder::kById
                          ? " ORDER BY id LIMIT ?6"
                          : " ORDER BY fitness DESC, id LIMIT ?6");
}

std::string CountGenomesSql(const GenomeQuery& q) {
  return absl::StrCat("SELECT COUNT(*)", GenomeFilterSql(q));
}

absl::StatusOr<PopulationRecord> LoadPopulation(Connection& db, int64_t id) {
  EVO_ASSIGN_OR_RETURN(Statement s,
                               db.Prepare(SelectPopulations("WHERE id = ?1")));
  s.BindInt(1, id);
  EVO_ASSIGN_OR_RETURN(const bool row, s.Step());
  if (!row) return PopulationNotFound(id);
  return ReadPopulation(s);
}

absl::StatusOr<std::vector<PopulationRecord>> LoadPopulations(
    Connection& db, int64_t after_id, int limit, const std::string& viewer) {
  EVO_ASSIGN_OR_RETURN(
      Statement s,
      db.Prepare(SelectPopulations(absl::StrCat(
          "WHERE id > ?1 AND (?3 = '' OR owner = ?3 OR owner = '' OR "
          "visibility = ",
          static_cast<int>(Visibility::kPublic),
          " OR (members_read = 1 AND EXISTS (SELECT 1 FROM sessions t "
          "JOIN session_members m ON m.session_id = t.id "
          "WHERE t.population_id = populations.id AND m.user = ?3))) "
          "ORDER BY id LIMIT ?2"))));
  s.BindInt(1, after_id);
  s.BindInt(2, limit);
  s.BindText(3, viewer);
  std::vector<PopulationRecord> populations;
  while (true) {
    EVO_ASSIGN_OR_RETURN(const bool row, s.Step());
    if (!row) return populations;
    EVO_ASSIGN_OR_RETURN(PopulationRecord p, ReadPopulation(s));
    populations.push_back(std::move(p));
  }
}

absl::StatusOr<int64_t> InsertPopulation(Connection& db,
                                         const PopulationRecord& record) {
  EVO_ASSIGN_OR_RETURN(Statement s, db.Prepare(InsertPopulationSql()));
  BindPopulation(record, &s);
  EVO_RETURN_IF_ERROR(s.Run());
  return db.LastInsertRowId();
}

absl::Status UpdateProgress(Connection& db, int64_t id, int64_t generation,
                            int64_t target_generation) {
  EVO_ASSIGN_OR_RETURN(
      Statement s, db.Prepare("UPDATE populations SET generation = ?2, "
                              "target_generation = ?3 WHERE id = ?1"));
  s.BindInt(1, id);
  s.BindInt(2, generation);
  s.BindInt(3, target_generation);
  EVO_RETURN_IF_ERROR(s.Run());
  if (db.Changes() == 0) return PopulationNotFound(id);
  return absl::OkStatus();
}

absl::Status DeletePopulationRow(Connection& db, int64_t id) {
  // ON DELETE CASCADE removes its genomes and their genome_parents rows.
  EVO_ASSIGN_OR_RETURN(
      Statement s, db.Prepare("DELETE FROM populations WHERE id = ?1"));
  s.BindInt(1, id);
  EVO_RETURN_IF_ERROR(s.Run());
  if (db.Changes() == 0) return PopulationNotFound(id);
  return absl::OkStatus();
}

absl::StatusOr<GenomeRecord> InsertGenome(Connection& db, int64_t population_id,
                                          int64_t generation, int index,
                                          const NewGenome& genome,
                                          int64_t create_time_ms) {
  GenomeRecord g =
      PendingRecord(population_id, generation, index, genome, create_time_ms);
  {
    EVO_ASSIGN_OR_RETURN(
        Statement s,
        db.Prepare(
            "INSERT INTO genomes (population_id, generation, idx, genes, "
            "origin, seed, creator, state, create_time_ms) "
            "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, 0, ?8)"));
    s.BindInt(1, population_id);
    s.BindInt(2, generation);
    s.BindInt(3, index);
    s.BindBlob(4, EncodeGenes(g.genes));
    s.BindInt(5, static_cast<int>(g.origin));
    s.BindInt(6, static_cast<int64_t>(g.seed));
    s.BindText(7, g.creator);
    s.BindInt(8, create_time_ms);
    EVO_RETURN_IF_ERROR(s.Run());
    g.id = db.LastInsertRowId();
  }
  EVO_ASSIGN_OR_RETURN(
      Statement s,
      db.Prepare("INSERT INTO genome_parents (genome_id, position, "
                 "parent_id) VALUES (?1, ?2, ?3)"));
  for (size_t i = 0; i < g.parents.size(); ++i) {
    s.Reset();
    s.BindInt(1, g.id);
    s.BindInt(2, static_cast<int64_t>(i));
    s.BindInt(3, g.parents[i]);
    EVO_RETURN_IF_ERROR(s.Run());
  }
  return g;
}

absl::StatusOr<std::vector<GenomeRecord>> InsertGenomes(
    Connection& db, int64_t population_id, int64_t generation,
    const std::vector<int>& indexes, const std::vector<NewGenome>& genomes,
    int64_t create_time_ms) {
  std::vector<GenomeRecord> records;
  records.reserve(genomes.size());
  for (size_t i = 0; i < genomes.size(); ++i) {
    EVO_ASSIGN_OR_RETURN(GenomeRecord record,
                         InsertGenome(db, population_id, generation, indexes[i],
                                      genomes[i], create_time_ms));
    records.push_back(std::move(record));
  }
  return records;
}

absl::StatusOr<std::optional<GenomeRecord>> FindGenome(Connection& db,
                                                       int64_t id) {
  GenomeRecord genome;
  {
    EVO_ASSIGN_OR_RETURN(
        Statement s, db.Prepare(absl::StrCat("SELECT ", kGenomeColumns,
                                             " FROM genomes WHERE id = ?1")));
    s.BindInt(1, id);
    EVO_ASSIGN_OR_RETURN(const bool row, s.Step());
    if (!row) return std::nullopt;
    EVO_ASSIGN_OR_RETURN(genome, ReadGenome(s));
  }
  EVO_RETURN_IF_ERROR(LoadParents(db, &genome));
  return genome;
}

absl::StatusOr<GenomeRecord> LoadGenome(Connection& db, int64_t id) {
  EVO_ASSIGN_OR_RETURN(std::optional<GenomeRecord> genome,
                               FindGenome(db, id));
  if (!genome.has_value()) return GenomeNotFound(id);
  return *std::move(genome);
}

absl::StatusOr<std::vector<GenomeRecord>> QueryGenomes(
    Connection& db, const GenomeQuery& query) {
  EVO_ASSIGN_OR_RETURN(Statement s, db.Prepare(ListGenomesSql(query)));
  BindGenomeQuery(query, &s);
  s.BindInt(6, query.limit);
  return ReadGenomes(db, s);
}

absl::StatusOr<int64_t> CountGenomeRows(Connection& db,
                                        const GenomeQuery& query) {
  EVO_ASSIGN_OR_RETURN(
      Statement s,
      db.Prepare(CountGenomesSql(query)));
  BindGenomeQuery(query, &s);
  EVO_ASSIGN_OR_RETURN(const bool row, s.Step());
  if (!row) return absl::InternalError("COUNT(*) returned no row");
  return s.Int(0);
}

absl::StatusOr<std::vector<GenomeRecord>> LoadDoneGenomes(Connection& db,
                                                          int64_t population_id,
                                                          int64_t generation) {
  EVO_ASSIGN_OR_RETURN(
      Statement s,
      db.Prepare(absl::StrCat(
          "SELECT ", kGenomeColumns,
          " FROM genomes INDEXED BY genomes_by_generation "
          "WHERE population_id = ?1 AND generation = ?2 AND state = ?3 "
          "ORDER BY id")));
  s.BindInt(1, population_id);
  s.BindInt(2, generation);
  s.BindInt(3, kDone);
  return ReadGenomes(db, s);
}

absl::StatusOr<std::vector<GenomeRecord>> LoadUnfinished(Connection& db) {
  EVO_ASSIGN_OR_RETURN(
      Statement s,
      db.Prepare(absl::StrCat("SELECT ", kGenomeColumns,
                              " FROM genomes INDEXED BY genomes_unfinished "
                              "WHERE state < 2 ORDER BY id")));
  return ReadGenomes(db, s);
}

absl::StatusOr<std::vector<GenomeRecord>> LoadUnfinishedIn(
    Connection& db, int64_t population_id) {
  EVO_ASSIGN_OR_RETURN(
      Statement s,
      db.Prepare(absl::StrCat("SELECT ", kGenomeColumns,
                              " FROM genomes WHERE population_id = ?1 AND "
                              "state < 2 ORDER BY id")));
  s.BindInt(1, population_id);
  return ReadGenomes(db, s);
}

absl::StatusOr<int64_t> CountAllUnfinished(Connection& db) {
  return db.QueryInt(
      "SELECT COUNT(*) FROM genomes INDEXED BY genomes_unfinished "
      "WHERE state < 2");
}

// The owner's populations (a scan of the small populations table), then each
// one's unfinished genomes by the (population_id, state) index: the cost grows
// with that user's queue, not with the genomes stored.
absl::StatusOr<int64_t> CountUnfinishedOfOwner(Connection& db,
                                               const std::string& owner) {
  EVO_ASSIGN_OR_RETURN(
      Statement s,
      db.Prepare("SELECT COUNT(*) FROM genomes INDEXED BY genomes_by_state "
                 "WHERE population_id IN "
                 "(SELECT id FROM populations WHERE owner = ?1) "
                 "AND state < 2"));
  s.BindText(1, owner);
  EVO_RETURN_IF_ERROR(s.Step().status());
  return s.Int(0);
}

absl::StatusOr<int64_t> CountPopulationsOf(Connection& db,
                                           const std::string& owner) {
  EVO_ASSIGN_OR_RETURN(
      Statement s,
      db.Prepare("SELECT COUNT(*) FROM populations WHERE owner = ?1"));
  s.BindText(1, owner);
  EVO_RETURN_IF_ERROR(s.Step().status());
  return s.Int(0);
}

absl::StatusOr<int64_t> CountUnfinishedIn(Connection& db, int64_t population_id,
                                          int64_t generation) {
  EVO_ASSIGN_OR_RETURN(
      Statement s,
      db.Prepare("SELECT COUNT(*) FROM genomes WHERE population_id = ?1 "
                 "AND generation = ?2 AND state < 2"));
  s.BindInt(1, population_id);
  s.BindInt(2, generation);
  EVO_RETURN_IF_ERROR(s.Step().status());
  return s.Int(0);
}

absl::StatusOr<int64_t> NextIndex(Connection& db, int64_t population_id,
                                  int64_t generation) {
  EVO_ASSIGN_OR_RETURN(
      Statement s, db.Prepare("SELECT COALESCE(MAX(idx) + 1, 0) FROM genomes "
                              "WHERE population_id = ?1 AND generation = ?2"));
  s.BindInt(1, population_id);
  s.BindInt(2, generation);
  EVO_RETURN_IF_ERROR(s.Step().status());
  return s.Int(0);
}

absl::Status SetRunning(Connection& db, int64_t genome_id) {
  EVO_ASSIGN_OR_RETURN(
      Statement s,
      db.Prepare("UPDATE genomes SET state = 1 WHERE id = ?1 AND state = 0"));
  s.BindInt(1, genome_id);
  return s.Run();
}

absl::Status SetOutcome(Connection& db, const EvaluationOutcome& outcome) {
  EVO_ASSIGN_OR_RETURN(
      Statement s,
      db.Prepare("UPDATE genomes SET state = ?2, fitness = ?3, "
                 "displacement = ?4, distance = ?5, head_height = ?6, "
                 "trace_hash = ?7, error = ?8, upright_displacement = ?9, "
                 "motor_clock = ?10, path_error = ?11 WHERE id = ?1"));
  s.BindInt(1, outcome.genome_id);
  if (outcome.ok) {
    s.BindInt(2, kDone);
    s.BindDouble(3, outcome.fitness);
    s.BindDouble(4, outcome.displacement);
    s.BindDouble(5, outcome.distance);
    s.BindDouble(6, outcome.head_height);
    s.BindInt(7, static_cast<int64_t>(outcome.trace_hash));
    s.BindText(8, "");
    s.BindDouble(9, outcome.upright_displacement);
    s.BindDouble(10, outcome.motor_clock);
    s.BindDouble(11, outcome.path_error);
  } else {
    s.BindInt(2, kFailed);
    for (int param = 3; param <= 7; ++param) s.BindNull(param);
    s.BindText(8, outcome.error);
    s.BindNull(9);
    s.BindNull(10);
    s.BindNull(11);
  }
  return s.Run();
}

absl::Status SetRunning(Connection& db, const std::vector<int64_t>& ids) {
  for (const int64_t id : ids) EVO_RETURN_IF_ERROR(SetRunning(db, id));
  return absl::OkStatus();
}

absl::Status SetOutcomes(Connection& db,
                         const std::vector<EvaluationOutcome>& outcomes) {
  for (const EvaluationOutcome& outcome : outcomes) {
    EVO_RETURN_IF_ERROR(SetOutcome(db, outcome));
  }
  return absl::OkStatus();
}

absl::StatusOr<int64_t> NewestGenomeIdIn(Connection& db) {
  // AUTOINCREMENT (migrations/0001): ids are never reused, so the counter in
  // sqlite_sequence is the largest ever assigned, deleted genomes included.
  return db.QueryInt(
      "SELECT COALESCE((SELECT seq FROM sqlite_sequence WHERE name = "
      "'genomes'), 0)");
}

absl::StatusOr<int64_t> DatabaseBytes(Connection& db) {
  return db.QueryInt(
      "SELECT page_count * page_size FROM pragma_page_count(), "
      "pragma_page_size()");
}

}  // namespace evo::storage::internal

// --- Users -----------------------------------------------------------------

namespace evo::storage::internal {
namespace {

constexpr char kUserColumns[] = "name, token_sha256, created_ms, revoked_ms";
UserRecord ReadUser(const Statement& s) {
  UserRecord u;
  u.name = s.Text(0);
  u.token_sha256 = s.Text(1);
  u.created_ms = s.Int(2);
  if (!s.IsNull(3)) u.revoked_ms = s.Int(3);
  return u;
}

// The user row where `column` = `value`, or nullopt.
absl::StatusOr<std::optional<UserRecord>> FindUserWhere(
    Connection& db, absl::string_view column, const std::string& value) {
  EVO_ASSIGN_OR_RETURN(
      Statement s,
      db.Prepare(absl::StrCat("SELECT ", kUserColumns, " FROM users WHERE ",
                              column, " = ?1")));
  s.BindText(1, value);
  EVO_ASSIGN_OR_RETURN(const bool row, s.Step());
  if (!row) return std::optional<UserRecord>();
  return std::optional<UserRecord>(ReadUser(s));
}

}  // namespace

absl::StatusOr<UserRecord> UpsertUser(Connection& db, const std::string& name,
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
  EVO_ASSIGN_OR_RETURN(
      Statement s,
      db.Prepare("INSERT INTO users (name, token_sha256, created_ms, "
                 "revoked_ms) VALUES (?1, ?2, ?3, NULL) "
                 "ON CONFLICT (name) DO UPDATE SET "
                 "token_sha256 = excluded.token_sha256, "
                 "created_ms = excluded.created_ms, revoked_ms = NULL"));
  s.BindText(1, name);
  s.BindText(2, token_sha256);
  s.BindInt(3, now_ms);
  EVO_RETURN_IF_ERROR(s.Run());
  return UserRecord{name, token_sha256, now_ms, std::nullopt};
}

absl::StatusOr<std::vector<UserRecord>> ListUserRows(Connection& db) {
  EVO_ASSIGN_OR_RETURN(
      Statement s, db.Prepare(absl::StrCat("SELECT ", kUserColumns,
                                           " FROM users ORDER BY name")));
  std::vector<UserRecord> users;
  for (;;) {
    EVO_ASSIGN_OR_RETURN(const bool row, s.Step());
    if (!row) return users;
    users.push_back(ReadUser(s));
  }
}

absl::Status RevokeUserRow(Connection& db, const std::string& name,
                           int64_t now_ms) {
  EVO_ASSIGN_OR_RETURN(const std::optional<UserRecord> existing,
                               FindUserWhere(db, "name", name));
  if (!existing.has_value()) {
    return absl::NotFoundError(absl::StrCat("user ", name, " does not exist"));
  }
  if (existing->revoked_ms.has_value()) return absl::OkStatus();
  EVO_ASSIGN_OR_RETURN(
      Statement s,
      db.Prepare("UPDATE users SET revoked_ms = ?2 WHERE name = ?1"));
  s.BindText(1, name);
  s.BindInt(2, now_ms);
  return s.Run();
}

absl::StatusOr<UserRecord> FindUserByHash(Connection& db,
                                          const std::string& token_sha256) {
  EVO_ASSIGN_OR_RETURN(const std::optional<UserRecord> user,
                               FindUserWhere(db, "token_sha256", token_sha256));
  if (!user.has_value() || user->revoked_ms.has_value()) {
    return absl::NotFoundError("no valid user has that token");
  }
  return *user;
}

}  // namespace evo::storage::internal
