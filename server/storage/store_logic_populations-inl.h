// Internal to server/storage (included by store_logic.h): StoreLogic's
// populations, genomes, evaluation, breeding and users.
#ifndef EVO_SERVER_STORAGE_STORE_LOGIC_POPULATIONS_INL_H_
#define EVO_SERVER_STORAGE_STORE_LOGIC_POPULATIONS_INL_H_

#include <algorithm>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <unordered_set>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "server/base/status_macros.h"
#include "server/storage/store_logic.h"

namespace evo::storage::internal {

// Inserts `genomes` as members of one generation, created at `now`;
// `next_index` < 0 keeps each genome's own index, otherwise they get
// next_index, next_index + 1, ...
// RESOURCE_EXHAUSTED when `owner`'s unfinished genomes plus
// adding_unfinished, or its populations plus adding_populations, would exceed
// the quota: "user alice has 900 evaluations queued and this request adds
// 900; the limit is 1000 (evod --max-queued-per-user)".
template <typename Db>
absl::Status CheckQuota(Db& db, const std::string& owner, const Quota& quota,
                        int64_t adding_unfinished, int64_t adding_populations) {
  const std::string user = owner.empty() ? "\"\" (no authentication)" : owner;
  if (quota.max_unfinished > 0 && adding_unfinished > 0) {
    EVO_ASSIGN_OR_RETURN(const int64_t queued,
                         CountUnfinishedOfOwner(db, owner));
    if (queued + adding_unfinished > quota.max_unfinished) {
      return absl::ResourceExhaustedError(absl::StrCat(
          "user ", user, " has ", queued,
          " evaluations queued and this request adds ", adding_unfinished,
          "; the limit is ", quota.max_unfinished, " (",
          quota.unfinished_setting, ")"));
    }
  }
  if (quota.max_populations > 0 && adding_populations > 0) {
    EVO_ASSIGN_OR_RETURN(const int64_t owned, CountPopulationsOf(db, owner));
    if (owned + adding_populations > quota.max_populations) {
      return absl::ResourceExhaustedError(absl::StrCat(
          "user ", user, " has ", owned, " populations; the limit is ",
          quota.max_populations, " (", quota.populations_setting, ")"));
    }
  }
  return absl::OkStatus();
}

template <typename Db>
absl::StatusOr<std::vector<GenomeRecord>> InsertGeneration(
    Db& db, int64_t population_id, int64_t generation,
    const std::vector<NewGenome>& genomes, int64_t next_index, int64_t now) {
  std::vector<int> indexes;
  indexes.reserve(genomes.size());
  for (size_t i = 0; i < genomes.size(); ++i) {
    indexes.push_back(
        next_index < 0
            ? genomes[i].index
            : static_cast<int>(next_index + static_cast<int64_t>(i)));
  }
  return InsertGenomes(db, population_id, generation, indexes, genomes, now);
}

// Inside a write: breeds generation p.generation + 1 from the done genomes of
// p.generation (complete), inserts it and advances the population to it with
// the given target.
template <typename Db>
absl::StatusOr<std::vector<GenomeRecord>> BreedAndInsert(
    Db& db, const PopulationRecord& p, int64_t target,
    const Store::Breeder& breed, const std::string& actor) {
  using Genomes = std::vector<GenomeRecord>;
  EVO_ASSIGN_OR_RETURN(Genomes done, LoadDoneGenomes(db, p.id, p.generation));
  // The breeder weighs votes and picks (GenomeRecord::points, picked).
  EVO_ASSIGN_OR_RETURN(const std::vector<Ballot> ballots,
                       LoadBallots(db, p.id, p.generation));
  AddBallots(ballots, &done);
  EVO_ASSIGN_OR_RETURN(const std::vector<NewGenome> children, breed(p, done));
  EVO_RETURN_IF_ERROR(CheckIndexes(children));
  EVO_ASSIGN_OR_RETURN(
      Genomes inserted,
      InsertGeneration(db, p.id, p.generation + 1, children, -1, NowMs()));
  EVO_RETURN_IF_ERROR(UpdateProgress(db, p.id, p.generation + 1, target));
  EVO_RETURN_IF_ERROR(
      InsertAdvancedEvents(db, p.id, p.generation + 1, actor, NowMs()));
  return inserted;
}

template <typename Backend>
absl::StatusOr<PopulationRecord> StoreLogic<Backend>::CreatePopulation(
    const PopulationRecord& population,
    const std::vector<NewGenome>& generation0, const Quota& quota) {
  EVO_RETURN_IF_ERROR(CheckPopulation(population));
  EVO_RETURN_IF_ERROR(CheckIndexes(generation0));
  return Write<PopulationRecord>(
      [&](Db& db) -> absl::StatusOr<PopulationRecord> {
        EVO_RETURN_IF_ERROR(CheckQuota(db, population.owner, quota,
                                       generation0.size(),
                                       /*adding_populations=*/1));
        PopulationRecord record = population;
        record.create_time_ms = NowMs();
        EVO_ASSIGN_OR_RETURN(record.id, InsertPopulation(db, record));
        EVO_RETURN_IF_ERROR(InsertGeneration(db, record.id, 0, generation0, -1,
                                             record.create_time_ms)
                                .status());
        return record;
      });
}

template <typename Backend>
absl::StatusOr<PopulationRecord> StoreLogic<Backend>::GetPopulation(
    int64_t id) {
  return Read<PopulationRecord>([&](Db& db) { return LoadPopulation(db, id); });
}

template <typename Backend>
absl::StatusOr<std::vector<PopulationRecord>>
StoreLogic<Backend>::ListPopulations(int64_t after_id, int limit,
                                     const std::string& viewer) {
  EVO_RETURN_IF_ERROR(CheckLimit(limit));
  return Read<std::vector<PopulationRecord>>(
      [&](Db& db) { return LoadPopulations(db, after_id, limit, viewer); });
}

template <typename Backend>
absl::Status StoreLogic<Backend>::DeletePopulation(int64_t id) {
  return WriteStatus([&](Db& db) { return DeletePopulationRow(db, id); });
}

template <typename Backend>
absl::StatusOr<PopulationRecord> StoreLogic<Backend>::AddTargetGenerations(
    int64_t id, int64_t generations) {
  if (generations < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("cannot add ", generations, " generations"));
  }
  return Write<PopulationRecord>(
      [&](Db& db) -> absl::StatusOr<PopulationRecord> {
        EVO_ASSIGN_OR_RETURN(PopulationRecord p, LoadPopulation(db, id));
        const int64_t base = std::max(p.target_generation, p.generation);
        if (generations > std::numeric_limits<int64_t>::max() - base) {
          return absl::InvalidArgumentError(
              absl::StrCat("a target of ", base, " + ", generations,
                           " generations overflows"));
        }
        p.target_generation = base + generations;
        EVO_RETURN_IF_ERROR(
            UpdateProgress(db, id, p.generation, p.target_generation));
        return p;
      });
}

template <typename Backend>
absl::StatusOr<PopulationRecord> StoreLogic<Backend>::CancelEvolution(
    int64_t id) {
  return Write<PopulationRecord>(
      [&](Db& db) -> absl::StatusOr<PopulationRecord> {
        EVO_ASSIGN_OR_RETURN(PopulationRecord p, LoadPopulation(db, id));
        p.target_generation = p.generation;
        EVO_RETURN_IF_ERROR(
            UpdateProgress(db, id, p.generation, p.target_generation));
        return p;
      });
}

template <typename Backend>
absl::StatusOr<std::vector<GenomeRecord>> StoreLogic<Backend>::AddGenomes(
    int64_t population_id, const std::vector<NewGenome>& genomes,
    const Quota& quota) {
  return Write<std::vector<GenomeRecord>>(
      [&](Db& db) -> absl::StatusOr<std::vector<GenomeRecord>> {
        EVO_ASSIGN_OR_RETURN(const PopulationRecord p,
                             LoadPopulation(db, population_id));
        EVO_RETURN_IF_ERROR(CheckQuota(db, p.owner, quota, genomes.size(),
                                       /*adding_populations=*/0));
        EVO_ASSIGN_OR_RETURN(const int64_t next,
                             NextIndex(db, population_id, p.generation));
        return InsertGeneration(db, population_id, p.generation, genomes, next,
                                NowMs());
      });
}

template <typename Backend>
absl::StatusOr<GenomeRecord> StoreLogic<Backend>::GetGenome(int64_t id) {
  return Read<GenomeRecord>([&](Db& db) { return LoadGenome(db, id); });
}

template <typename Backend>
absl::StatusOr<std::vector<GenomeRecord>> StoreLogic<Backend>::ListGenomes(
    const GenomeQuery& query) {
  EVO_RETURN_IF_ERROR(CheckLimit(query.limit));
  if (query.after_fitness.has_value()) {
    EVO_RETURN_IF_ERROR(NotNaN(*query.after_fitness, "after_fitness"));
  }
  return Read<std::vector<GenomeRecord>>(
      [&](Db& db) -> absl::StatusOr<std::vector<GenomeRecord>> {
        EVO_RETURN_IF_ERROR(LoadPopulation(db, query.population_id).status());
        if (query.order == GenomeOrder::kByFitnessDesc &&
            query.state.has_value() && *query.state != GenomeState::kDone) {
          return std::vector<GenomeRecord>();  // only done genomes have one
        }
        return QueryGenomes(db, query);
      });
}

template <typename Backend>
absl::StatusOr<int64_t> StoreLogic<Backend>::CountGenomes(
    const GenomeQuery& query) {
  if (query.after_fitness.has_value()) {
    EVO_RETURN_IF_ERROR(NotNaN(*query.after_fitness, "after_fitness"));
  }
  return Read<int64_t>([&](Db& db) -> absl::StatusOr<int64_t> {
    EVO_RETURN_IF_ERROR(LoadPopulation(db, query.population_id).status());
    if (query.order == GenomeOrder::kByFitnessDesc && query.state.has_value() &&
        *query.state != GenomeState::kDone) {
      return 0;  // as ListGenomes: only done genomes have a fitness
    }
    return CountGenomeRows(db, query);
  });
}

template <typename Backend>
absl::StatusOr<int64_t> StoreLogic<Backend>::NewestGenomeId() {
  return Read<int64_t>([](Db& db) { return NewestGenomeIdIn(db); });
}

template <typename Backend>
absl::StatusOr<GenerationSummary> StoreLogic<Backend>::SummarizeGeneration(
    int64_t population_id, int64_t generation) {
  return Read<GenerationSummary>(
      [&](Db& db) -> absl::StatusOr<GenerationSummary> {
        EVO_ASSIGN_OR_RETURN(const PopulationRecord p,
                             LoadPopulation(db, population_id));
        if (generation < 0 || generation > p.generation) {
          return absl::NotFoundError(
              absl::StrCat("generation ", generation, " of population ",
                           population_id, " does not exist"));
        }
        EVO_ASSIGN_OR_RETURN(
            std::vector<GenerationSummary> summaries,
            SummarizeGenerationRows(db, population_id, generation, generation));
        return summaries.front();
      });
}

template <typename Backend>
absl::StatusOr<std::vector<GenerationSummary>>
StoreLogic<Backend>::SummarizeGenerations(int64_t population_id,
                                          int64_t first_generation, int limit) {
  EVO_RETURN_IF_ERROR(CheckLimit(limit));
  if (first_generation < 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "first_generation is ", first_generation, "; it must be >= 0"));
  }
  return Read<std::vector<GenerationSummary>>(
      [&](Db& db) -> absl::StatusOr<std::vector<GenerationSummary>> {
        EVO_ASSIGN_OR_RETURN(const PopulationRecord p,
                             LoadPopulation(db, population_id));
        if (first_generation > p.generation) {
          return std::vector<GenerationSummary>();
        }
        const int64_t last =
            std::min(p.generation, first_generation + (limit - 1));
        return SummarizeGenerationRows(db, population_id, first_generation,
                                       last);
      });
}

template <typename Backend>
absl::StatusOr<std::vector<GenomeRecord>>
StoreLogic<Backend>::ListUnfinished() {
  return Read<std::vector<GenomeRecord>>(
      [&](Db& db) { return LoadUnfinished(db); });
}

template <typename Backend>
absl::StatusOr<std::vector<GenomeRecord>> StoreLogic<Backend>::ListUnfinished(
    int64_t population_id) {
  return Read<std::vector<GenomeRecord>>(
      [&](Db& db) { return LoadUnfinishedIn(db, population_id); });
}

template <typename Backend>
absl::Status StoreLogic<Backend>::MarkRunning(
    const std::vector<int64_t>& genome_ids) {
  if (genome_ids.empty()) return absl::OkStatus();
  return WriteStatusBulk([&](Db& db) -> absl::Status {
    EVO_RETURN_IF_ERROR(CheckLeaseOfGenomes(db, genome_ids));
    return SetRunning(db, genome_ids);
  });
}

template <typename Backend>
absl::Status StoreLogic<Backend>::RecordOutcomes(
    const std::vector<EvaluationOutcome>& outcomes) {
  if (outcomes.empty()) return absl::OkStatus();
  std::vector<EvaluationOutcome> storable;
  std::vector<int64_t> ids;
  storable.reserve(outcomes.size());
  ids.reserve(outcomes.size());
  for (const EvaluationOutcome& outcome : outcomes) {
    storable.push_back(Storable(outcome));
    ids.push_back(outcome.genome_id);
  }
  return WriteStatusBulk([&](Db& db) -> absl::Status {
    EVO_RETURN_IF_ERROR(CheckLeaseOfGenomes(db, ids));
    return SetOutcomes(db, storable);
  });
}

template <typename Backend>
absl::StatusOr<std::vector<GenomeRecord>>
StoreLogic<Backend>::AdvanceGeneration(int64_t population_id,
                                       int64_t from_generation,
                                       const Breeder& breed) {
  using Genomes = std::vector<GenomeRecord>;
  return WriteBulk<Genomes>([&](Db& db) -> absl::StatusOr<Genomes> {
    EVO_ASSIGN_OR_RETURN(const PopulationRecord p,
                         LoadPopulation(db, population_id));
    EVO_RETURN_IF_ERROR(CheckLeaseOf(db, population_id));
    if (p.generation != from_generation ||
        p.target_generation <= from_generation) {
      return Genomes();
    }
    EVO_ASSIGN_OR_RETURN(const int64_t unfinished,
                         CountUnfinishedIn(db, population_id, from_generation));
    if (unfinished > 0) return Genomes();
    return BreedAndInsert(db, p, p.target_generation, breed, "");
  });
}

template <typename Backend>
absl::StatusOr<std::vector<GenomeRecord>> StoreLogic<Backend>::AdvanceNow(
    int64_t population_id, int64_t expected_generation, const Breeder& breed,
    const std::string& actor, const Quota& quota) {
  using Genomes = std::vector<GenomeRecord>;
  return Write<Genomes>([&](Db& db) -> absl::StatusOr<Genomes> {
    EVO_ASSIGN_OR_RETURN(const PopulationRecord p,
                         LoadPopulation(db, population_id));
    if (p.generation != expected_generation) {
      return absl::FailedPreconditionError(
          absl::StrCat("the current generation is ", p.generation));
    }
    EVO_ASSIGN_OR_RETURN(const int64_t unfinished,
                         CountUnfinishedIn(db, population_id, p.generation));
    if (unfinished > 0) {
      return absl::FailedPreconditionError(absl::StrCat(
          "generation ", p.generation, " is still being evaluated"));
    }
    EVO_RETURN_IF_ERROR(
        CheckQuota(db, p.owner, quota, p.size, /*adding_populations=*/0));
    return BreedAndInsert(
        db, p, std::max(p.target_generation, p.generation + 1), breed, actor);
  });
}

template <typename Backend>
absl::StatusOr<std::vector<GenomeRecord>> StoreLogic<Backend>::ListAncestors(
    int64_t genome_id, int depth) {
  if (depth < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("ancestor depth ", depth, " is negative"));
  }
  using Genomes = std::vector<GenomeRecord>;
  return Read<Genomes>([&](Db& db) -> absl::StatusOr<Genomes> {
    EVO_ASSIGN_OR_RETURN(const GenomeRecord genome, LoadGenome(db, genome_id));
    Genomes ancestors;
    std::unordered_set<int64_t> seen = {genome_id};
    // Appends the parents not seen yet that still exist, in order.
    auto visit = [&](const std::vector<int64_t>& parents) -> absl::Status {
      for (const int64_t id : parents) {
        if (!seen.insert(id).second) continue;
        EVO_ASSIGN_OR_RETURN(std::optional<GenomeRecord> parent,
                             FindGenome(db, id));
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

template <typename Backend>
absl::StatusOr<UserRecord> StoreLogic<Backend>::AddUser(
    const std::string& name, const std::string& token_sha256) {
  return Write<UserRecord>(
      [&](Db& db) { return UpsertUser(db, name, token_sha256, NowMs()); });
}

template <typename Backend>
absl::Status StoreLogic<Backend>::RevokeUser(const std::string& name) {
  return WriteStatus([&](Db& db) { return RevokeUserRow(db, name, NowMs()); });
}

template <typename Backend>
absl::StatusOr<UserRecord> StoreLogic<Backend>::FindUserByTokenHash(
    const std::string& token_sha256) {
  return Read<UserRecord>(
      [&](Db& db) { return FindUserByHash(db, token_sha256); });
}

template <typename Backend>
absl::StatusOr<int64_t> StoreLogic<Backend>::CountUnfinished() {
  return Read<int64_t>([&](Db& db) { return CountAllUnfinished(db); });
}

template <typename Backend>
absl::StatusOr<int64_t> StoreLogic<Backend>::CountUnfinishedByOwner(
    const std::string& owner) {
  return Read<int64_t>(
      [&](Db& db) { return CountUnfinishedOfOwner(db, owner); });
}

template <typename Backend>
absl::StatusOr<int64_t> StoreLogic<Backend>::DatabaseSizeBytes() {
  return Read<int64_t>([](Db& db) { return DatabaseBytes(db); });
}

}  // namespace evo::storage::internal

#endif  // EVO_SERVER_STORAGE_STORE_LOGIC_POPULATIONS_INL_H_
