#include "server/storage/store_checks.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <unordered_map>
#include <unordered_set>
#include <utility>

#include "absl/strings/str_cat.h"
#include "server/base/status_macros.h"

namespace evo::storage::internal {

constexpr int kMaxLimit = 10000;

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

absl::Status CheckVisibility(Visibility visibility) {
  if (visibility != Visibility::kPrivate && visibility != Visibility::kPublic &&
      visibility != Visibility::kMembers) {
    return absl::InvalidArgumentError(
        absl::StrCat("visibility ", static_cast<int>(visibility),
                     " is not private (1), public (2) or members (3)"));
  }
  return absl::OkStatus();
}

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
  // The service validates the path against the species; here only that a
  // FOLLOW_PATH population has one and no other does.
  if ((p.fitness == FitnessMetric::kFollowPath) == p.fitness_path.empty()) {
    return absl::InvalidArgumentError(
        p.fitness_path.empty()
            ? "fitness_path: a FOLLOW_PATH population needs a path"
            : "fitness_path: only a FOLLOW_PATH population has a path");
  }
  return CheckVisibility(p.visibility);
}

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

EvaluationOutcome Storable(const EvaluationOutcome& o) {
  if (!o.ok) return o;
  const std::pair<double, const char*> measures[] = {
      {o.fitness, "fitness"},
      {o.displacement, "displacement"},
      {o.distance, "distance"},
      {o.head_height, "head_height"},
      {o.upright_displacement, "upright_displacement"},
      {o.motor_clock, "motor_clock"},
      {o.path_error, "path_error"},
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

absl::Status PopulationNotFound(int64_t id) {
  return absl::NotFoundError(
      absl::StrCat("population ", id, " does not exist"));
}

absl::Status GenomeNotFound(int64_t id) {
  return absl::NotFoundError(absl::StrCat("genome ", id, " does not exist"));
}

absl::Status SessionNotFound(int64_t id) {
  return absl::NotFoundError(absl::StrCat("session ", id, " does not exist"));
}

absl::Status GalleryEntryNotFound(int64_t id) {
  return absl::NotFoundError(
      absl::StrCat("gallery entry ", id, " does not exist"));
}

constexpr size_t kMaxUserName = 64;

absl::Status CheckUserName(const std::string& name) {
  const bool valid_chars = std::all_of(name.begin(), name.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') ||
           (c >= '0' && c <= '9') || c == '_' || c == '.' || c == '-';
  });
  if (name.empty() || name.size() > kMaxUserName || !valid_chars) {
    return absl::InvalidArgumentError(
        absl::StrCat("user name \"", name,
                     "\" must be 1-64 characters of A-Z a-z 0-9 _ . -"));
  }
  return absl::OkStatus();
}

absl::Status CheckTokenHash(const std::string& hash) {
  const bool hex = std::all_of(hash.begin(), hash.end(), [](char c) {
    return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f');
  });
  if (hash.size() != 64 || !hex) {
    return absl::InvalidArgumentError(
        "a token hash must be 64 lowercase hex digits (SHA-256)");
  }
  return absl::OkStatus();
}

GenomeRecord PendingRecord(int64_t population_id, int64_t generation, int index,
                           const NewGenome& genome, int64_t create_time_ms) {
  GenomeRecord g;
  g.population_id = population_id;
  g.generation = generation;
  g.index = index;
  g.genes = genome.genes;
  g.origin = genome.origin;
  g.parents = genome.parents;
  g.seed = genome.seed;
  g.creator = genome.creator;
  g.state = GenomeState::kPending;
  g.create_time_ms = create_time_ms;
  return g;
}

void AddBallots(const std::vector<Ballot>& ballots,
                std::vector<GenomeRecord>* genomes) {
  std::unordered_map<int64_t, GenomeRecord*> by_id;
  for (GenomeRecord& g : *genomes) by_id[g.id] = &g;
  for (const Ballot& b : ballots) {
    auto it = by_id.find(b.genome_id);
    if (it == by_id.end()) continue;  // not done
    it->second->points += b.value;
    it->second->picked = it->second->picked || b.picked;
  }
}

std::string EncodeGenes(const std::vector<double>& genes) {
  std::string blob(genes.size() * 8, '\0');
  for (size_t i = 0; i < genes.size(); ++i) {
    const uint64_t bits = std::bit_cast<uint64_t>(genes[i]);
    for (size_t b = 0; b < 8; ++b) {
      blob[i * 8 + b] = static_cast<char>((bits >> (8 * b)) & 0xff);
    }
  }
  return blob;
}

absl::StatusOr<std::vector<double>> DecodeDoubles(absl::string_view blob,
                                                  absl::string_view column,
                                                  int64_t population_id) {
  if (blob.size() % 8 != 0) {
    return absl::InternalError(absl::StrCat("population ", population_id, ": ",
                                            column, " of ", blob.size(),
                                            " bytes, not a multiple of 8"));
  }
  return DecodeGenes(blob, 0);
}

std::string EncodeMapElites(const std::optional<MapElitesGrid>& grid) {
  if (!grid.has_value()) return "";
  const GaitAxisRecord& x = grid->x;
  const GaitAxisRecord& y = grid->y;
  return EncodeGenes({static_cast<double>(x.measure), x.min, x.max,
                      static_cast<double>(x.bins),
                      static_cast<double>(y.measure), y.min, y.max,
                      static_cast<double>(y.bins)});
}

absl::StatusOr<std::optional<MapElitesGrid>> DecodeMapElites(
    absl::string_view blob, int64_t population_id) {
  if (blob.empty()) return std::nullopt;
  if (blob.size() != 64) {
    return absl::InternalError(absl::StrCat("population ", population_id,
                                            ": map_elites of ", blob.size(),
                                            " bytes, not 64"));
  }
  EVO_ASSIGN_OR_RETURN(const std::vector<double> v,
                       DecodeGenes(blob, population_id));
  MapElitesGrid grid;
  grid.x = {static_cast<GaitMeasure>(static_cast<int>(v[0])), v[1], v[2],
            static_cast<int>(v[3])};
  grid.y = {static_cast<GaitMeasure>(static_cast<int>(v[4])), v[5], v[6],
            static_cast<int>(v[7])};
  return grid;
}

absl::StatusOr<std::vector<double>> DecodeGenes(absl::string_view blob,
                                                int64_t genome_id) {
  if (blob.size() % 8 != 0) {
    return absl::InternalError(absl::StrCat("genome ", genome_id, ": genes of ",
                                            blob.size(),
                                            " bytes, not a multiple of 8"));
  }
  std::vector<double> genes(blob.size() / 8);
  for (size_t i = 0; i < genes.size(); ++i) {
    uint64_t bits = 0;
    for (size_t b = 0; b < 8; ++b) {
      bits |= uint64_t{static_cast<unsigned char>(blob[i * 8 + b])} << (8 * b);
    }
    genes[i] = std::bit_cast<double>(bits);
  }
  return genes;
}

}  // namespace evo::storage::internal
