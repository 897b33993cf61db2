// Selection scores and BreedGeneration (docs/model.md section 6, "Selection" and
// "A generation").
#include "server/evolution/breeding.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "server/sim/math.h"

namespace evo::evolution {
namespace {

// The candidates breeding draws from, and what selection needs about them.
struct Pool {
  std::vector<size_t> members;  // candidate indices, in candidate order
  std::vector<double> scores;   // SelectionScores of all candidates
  // Fitness-proportional: cumulative[k] = sum_{j <= k} (score_j - min score);
  // last_positive is the last member position with a positive weight.
  std::vector<double> cumulative;
  size_t last_positive = 0;
};

// a ranks before b: higher score, then lower id, then earlier position.
bool Better(const std::vector<Candidate>& candidates, const Pool& pool,
            size_t a, size_t b) {
  if (pool.scores[a] != pool.scores[b]) return pool.scores[a] > pool.scores[b];
  if (candidates[a].id != candidates[b].id) {
    return candidates[a].id < candidates[b].id;
  }
  return a < b;
}

absl::Status CheckCandidates(const std::vector<Candidate>& candidates) {
  if (candidates.empty()) {
    return absl::InvalidArgumentError("there are no candidates to breed from");
  }
  const size_t gene_count = candidates[0].genes.size();
  for (size_t i = 0; i < candidates.size(); ++i) {
    const Candidate& c = candidates[i];
    if (c.genes.size() != gene_count) {
      return absl::InvalidArgumentError(
          absl::StrCat("candidate ", i, " (genome ", c.id, ") has ",
                       c.genes.size(), " genes; candidate 0 has ", gene_count));
    }
    if (!std::isfinite(c.fitness) || !std::isfinite(c.points)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "candidate ", i, " (genome ", c.id, ") has fitness ", c.fitness,
          " and points ", c.points, "; both must be finite"));
    }
  }
  return absl::OkStatus();
}

// Weights w_k = score_k - min over the pool; their running sum in member order.
absl::Status PrepareProportional(Pool* pool) {
  double lowest = pool->scores[pool->members[0]];
  for (size_t m : pool->members) lowest = std::min(lowest, pool->scores[m]);
  double sum = 0;
  pool->cumulative.reserve(pool->members.size());
  for (size_t k = 0; k < pool->members.size(); ++k) {
    const double weight = pool->scores[pool->members[k]] - lowest;
    if (weight > 0) pool->last_positive = k;
    sum += weight;
    pool->cumulative.push_back(sum);
  }
  if (!std::isfinite(sum)) {
    return absl::InvalidArgumentError(
        "the fitness-proportional weights overflow; the scores are too far "
        "apart");
  }
  return absl::OkStatus();
}

absl::StatusOr<Pool> MakePool(const std::vector<Candidate>& candidates,
                              const BreedingSettings& settings) {
  Pool pool;
  pool.scores = SelectionScores(candidates, settings.vote_weight);
  for (size_t i = 0; i < candidates.size(); ++i) {
    if (!std::isfinite(pool.scores[i])) {
      return absl::InvalidArgumentError(absl::StrCat(
          "the selection score of candidate ", i, " (genome ", candidates[i].id,
          ") is ", pool.scores[i], "; it must be finite"));
    }
    if (!settings.picks_only || candidates[i].picked) pool.members.push_back(i);
  }
  if (settings.picks_only && pool.members.empty()) {
    return absl::FailedPreconditionError("no genome is picked");
  }
  if (settings.selection == SelectionMode::kFitnessProportional) {
    absl::Status status = PrepareProportional(&pool);
    if (!status.ok()) return status;
  }
  return pool;
}

// tournament_size members drawn with Below(pool size), with replacement; the
// best (Better) wins.
size_t SelectTournament(const std::vector<Candidate>& candidates,
                        const Pool& pool, int tournament_size,
                        RandomStream* stream) {
  const uint64_t n = pool.members.size();
  size_t best = pool.members[stream->Below(n)];
  for (int t = 1; t < tournament_size; ++t) {
    const size_t entrant = pool.members[stream->Below(n)];
    if (Better(candidates, pool, entrant, best)) best = entrant;
  }
  return best;
}

// One u = Uniform(). With total weight W > 0: the first member k whose
// cumulative weight exceeds u W (a zero weight is never chosen; if rounding
// puts u W at W, the last positive weight). With W = 0: member floor(u n),
// uniform.
size_t SelectProportional(const Pool& pool, RandomStream* stream) {
  const double u = stream->Uniform();
  const size_t n = pool.members.size();
  const double total = pool.cumulative.back();
  if (!(total > 0)) {
    const size_t k = static_cast<size_t>(u * static_cast<double>(n));
    return pool.members[std::min(k, n - 1)];
  }
  const double target = u * total;
  const auto it =
      std::upper_bound(pool.cumulative.begin(), pool.cumulative.end(), target);
  const size_t k = it == pool.cumulative.end()
                       ? pool.last_positive
                       : static_cast<size_t>(it - pool.cumulative.begin());
  return pool.members[k];
}

size_t Select(const std::vector<Candidate>& candidates, const Pool& pool,
              const BreedingSettings& settings, RandomStream* stream) {
  if (settings.selection == SelectionMode::kFitnessProportional) {
    return SelectProportional(pool, stream);
  }
  return SelectTournament(candidates, pool, settings.tournament_size, stream);
}

// Child i >= elite count: everything from RandomStream(seed).
Offspring BreedChild(const std::vector<Candidate>& candidates, const Pool& pool,
                     const BreedingSettings& settings, uint64_t seed) {
  return BreedOne(
      settings, seed, [&](RandomStream* stream) -> const Candidate& {
        return candidates[Select(candidates, pool, settings, stream)];
      });
}

}  // namespace

Offspring BreedOne(const BreedingSettings& settings, uint64_t seed,
                   absl::FunctionRef<const Candidate&(RandomStream*)> pick) {
  RandomStream stream(seed);
  Offspring child;
  child.seed = seed;
  const Candidate& a = pick(&stream);
  if (settings.reproduction == ReproductionMode::kSexual) {
    const Candidate& b = pick(&stream);
    child.genes = Crossover(a.genes, b.genes, settings.crossover, &stream);
    child.origin = Origin::kCrossover;
    child.parents = {a.id, b.id};
  } else {
    child.genes = a.genes;
    child.origin = Origin::kMutation;
    child.parents = {a.id};
  }
  Mutate(settings.mutation_rate, settings.mutation_sigma, &stream,
         &child.genes);
  return child;
}

// mean = sum f / N;  s = sqrt(sum (f - mean)^2 / N);
// score_i = f_i + (weight * points_i) * s.
std::vector<double> SelectionScores(const std::vector<Candidate>& candidates,
                                    double vote_weight) {
  std::vector<double> scores;
  if (candidates.empty()) return scores;
  const double n = static_cast<double>(candidates.size());
  double sum = 0;
  for (const Candidate& c : candidates) sum += c.fitness;
  const double mean = sum / n;
  double squares = 0;
  for (const Candidate& c : candidates) {
    const double d = c.fitness - mean;
    squares += d * d;
  }
  const double s = sim::Sqrt(squares / n);
  scores.reserve(candidates.size());
  for (const Candidate& c : candidates) {
    scores.push_back(c.fitness + (vote_weight * c.points) * s);
  }
  return scores;
}

absl::StatusOr<std::vector<Offspring>> BreedGeneration(
    const std::vector<Candidate>& candidates, int size,
    const BreedingSettings& settings, uint64_t population_seed,
    int64_t generation) {
  absl::Status status = ValidateBreedingSettings(settings, size);
  if (!status.ok()) return status;
  if (generation < 1) {
    return absl::InvalidArgumentError(absl::StrCat(
        "generation is ", generation, "; a bred generation must be >= 1"));
  }
  status = CheckCandidates(candidates);
  if (!status.ok()) return status;
  absl::StatusOr<Pool> pool = MakePool(candidates, settings);
  if (!pool.ok()) return pool.status();

  // Elites: the pool sorted by Better, the first min(elitism, pool size).
  std::vector<size_t> ranked = pool->members;
  std::sort(ranked.begin(), ranked.end(), [&](size_t a, size_t b) {
    return Better(candidates, *pool, a, b);
  });
  const size_t elites =
      std::min(static_cast<size_t>(settings.elitism), ranked.size());

  std::vector<Offspring> children;
  children.reserve(static_cast<size_t>(size));
  const uint64_t gen = static_cast<uint64_t>(generation);
  for (size_t i = 0; i < static_cast<size_t>(size); ++i) {
    const uint64_t seed = StreamSeed(population_seed, gen, i);
    if (i < elites) {
      const Candidate& elite = candidates[ranked[i]];
      Offspring child;
      child.genes = elite.genes;
      child.origin = Origin::kElite;
      child.parents = {elite.id};
      child.seed = seed;
      children.push_back(std::move(child));
    } else {
      children.push_back(BreedChild(candidates, *pool, settings, seed));
    }
  }
  return children;
}

}  // namespace evo::evolution
