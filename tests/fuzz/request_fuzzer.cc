// libFuzzer target: random bytes through evod's request decoding and
// validation, without a server or a database (issue 5).
//
// The first byte picks an evo.v1 request type; the rest is parsed with
// ParseFromArray as that message (bytes that do not parse are dropped, as
// gRPC drops them). A parsed request goes through what evod does with it
// before touching the store: proto -> domain conversion (convert.cc), resource
// names (names.cc), page tokens (page_token.cc), settings, gene and breeding
// validation (sim, evolution), and, when cheap, the evaluation or the
// mutation and crossover the request asks for. Besides crashes and sanitizer
// reports, the checks below abort on broken promises: a name or token that
// decodes must re-encode to the same value, settings that validate must
// survive a proto round trip, accepted genes and the children of accepted
// operators must be valid genomes, and evaluations report finite metrics.
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "evo/v1/evo.pb.h"
#include "google/protobuf/stubs/logging.h"
#include "server/evolution/breeding.h"
#include "server/service/convert.h"
#include "server/service/names.h"
#include "server/service/page_token.h"
#include "server/sim/evaluate.h"
#include "server/sim/species.h"

namespace evo::fuzz {
namespace {

namespace v1 = ::evo::v1;
using service::PagePosition;

// Evaluations longer than this many steps are validated but not run.
constexpr int64_t kMaxFuzzSteps = 2000;
// Mutate/Crossover children made per input (the server allows 100).
constexpr int kMaxChildren = 4;
// The queries page tokens are bound to here (the seed corpus uses them too).
constexpr char kPopulationsQuery[] = "populations";
constexpr char kGenomesQuery[] = "genomes";
constexpr char kBroodQuery[] = "brood/1/0";

#define FUZZ_CHECK(condition)                                               \
  do {                                                                      \
    if (!(condition)) {                                                     \
      std::fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, \
                   #condition);                                             \
      std::abort();                                                         \
    }                                                                       \
  } while (0)

// A name that parses names the same id when rebuilt.
void CheckName(const std::string& name, char kind) {
  absl::StatusOr<int64_t> id =
      kind == 'p'   ? service::ParsePopulationName(name, "name")
      : kind == 'g' ? service::ParseGenomeName(name, "name")
                    : service::ParseSessionName(name, "name");
  if (!id.ok()) {
    FUZZ_CHECK(absl::IsInvalidArgument(id.status()));
    return;
  }
  FUZZ_CHECK(*id > 0);
  const std::string canonical = kind == 'p'   ? service::PopulationName(*id)
                                : kind == 'g' ? service::GenomeName(*id)
                                              : service::SessionName(*id);
  absl::StatusOr<int64_t> again =
      kind == 'p'   ? service::ParsePopulationName(canonical, "name")
      : kind == 'g' ? service::ParseGenomeName(canonical, "name")
                    : service::ParseSessionName(canonical, "name");
  FUZZ_CHECK(again.ok() && *again == *id);
}

// A token that decodes re-encodes to one that decodes to the same position.
void CheckPageToken(const std::string& token, const std::string& query) {
  if (token.empty()) return;
  absl::StatusOr<PagePosition> position =
      service::DecodePageToken(token, query);
  if (!position.ok()) {
    FUZZ_CHECK(absl::IsInvalidArgument(position.status()));
    return;
  }
  FUZZ_CHECK(position->last_id >= 0);
  absl::StatusOr<PagePosition> again = service::DecodePageToken(
      service::EncodePageToken(query, *position), query);
  FUZZ_CHECK(again.ok() && again->last_id == position->last_id);
  FUZZ_CHECK(std::bit_cast<uint64_t>(again->last_fitness) ==
             std::bit_cast<uint64_t>(position->last_fitness));
}

// Settings that validate come back bit for bit through the proto.
absl::StatusOr<sim::Settings> CheckSettings(
    const v1::SimulationSettings& proto) {
  absl::StatusOr<sim::Settings> settings = service::SettingsFromProto(proto);
  if (!settings.ok()) {
    FUZZ_CHECK(absl::IsInvalidArgument(settings.status()));
    return settings;
  }
  FUZZ_CHECK(settings->step_count() >= 1);
  FUZZ_CHECK(settings->step_count() <=
             sim::kMaxDurationSeconds * sim::kMaxStepsPerSecond);
  v1::SimulationSettings round_trip, again_proto;
  service::SettingsToProto(*settings, &round_trip);
  absl::StatusOr<sim::Settings> again = service::SettingsFromProto(round_trip);
  FUZZ_CHECK(again.ok());
  service::SettingsToProto(*again, &again_proto);
  FUZZ_CHECK(round_trip.SerializeAsString() == again_proto.SerializeAsString());
  return settings;
}

void CheckEvaluation(const sim::Evaluation& e, const sim::Settings& settings,
                     bool traced) {
  FUZZ_CHECK(std::isfinite(e.displacement) && std::isfinite(e.distance) &&
             std::isfinite(e.head_height));
  FUZZ_CHECK(e.steps == settings.step_count());
  FUZZ_CHECK(e.trace.has_value() == traced);
  if (!traced) return;
  const sim::MotionTrace& t = *e.trace;
  FUZZ_CHECK(t.positions.size() ==
             t.times.size() * static_cast<size_t>((t.node_count + 1) * t.dims));
  v1::MotionTrace proto;
  service::TraceToProto(t, &proto);
  FUZZ_CHECK(proto.positions_size() == static_cast<int>(t.positions.size()));
}

// Evaluate / BatchEvaluate: the whole EvaluateOne path, run when short.
void FuzzEvaluate(const v1::EvaluateRequest& request) {
  absl::StatusOr<const sim::Species*> species =
      sim::FindSpecies(request.species());
  absl::StatusOr<sim::Settings> settings = CheckSettings(request.settings());
  const std::vector<double> genes = service::GenesFromProto(request.genes());
  if (!species.ok() || !settings.ok()) return;
  if (!sim::ValidateGenes(**species, genes).ok()) {
    FUZZ_CHECK(!sim::Evaluate(request.species(), genes, *settings).ok());
    return;
  }
  if (settings->step_count() > kMaxFuzzSteps) return;
  sim::EvaluationOptions options;
  options.record_trace = request.include_trace();
  absl::StatusOr<sim::Evaluation> e =
      sim::Evaluate(request.species(), genes, *settings, options);
  if (!e.ok()) {
    // Only a non-finite simulation may fail a valid request.
    FUZZ_CHECK(absl::IsInternal(e.status()));
    return;
  }
  CheckEvaluation(*e, *settings, options.record_trace);
  v1::EvaluateResponse response;
  service::MetricsToProto(*e, response.mutable_metrics());
}

// Breeding settings over `base`, validated for a population of `size`.
absl::StatusOr<evolution::BreedingSettings> CheckBreeding(
    const v1::BreedingSettings& proto, int size) {
  absl::StatusOr<evolution::BreedingSettings> breeding =
      service::BreedingFromProto(proto, evolution::BreedingSettings{});
  if (!breeding.ok()) return breeding;
  absl::Status valid = evolution::ValidateBreedingSettings(*breeding, size);
  if (!valid.ok()) {
    FUZZ_CHECK(absl::IsInvalidArgument(valid));
    return valid;
  }
  v1::BreedingSettings round_trip;
  service::BreedingToProto(*breeding, &round_trip);
  absl::StatusOr<evolution::BreedingSettings> again =
      service::BreedingFromProto(round_trip, evolution::BreedingSettings{});
  FUZZ_CHECK(again.ok());
  FUZZ_CHECK(evolution::ValidateBreedingSettings(*again, size).ok());
  return breeding;
}

void FuzzCreatePopulation(const v1::CreatePopulationRequest& request) {
  absl::StatusOr<const sim::Species*> species =
      sim::FindSpecies(request.species());
  absl::StatusOr<sim::Settings> settings = CheckSettings(request.settings());
  absl::StatusOr<evolution::BreedingSettings> breeding =
      CheckBreeding(request.breeding(), request.size());
  absl::StatusOr<storage::FitnessMetric> fitness =
      service::FitnessFromProto(request.fitness());
  absl::StatusOr<storage::Visibility> visibility =
      service::VisibilityFromProto(request.visibility());
  if (!species.ok() || !settings.ok() || !breeding.ok() || !fitness.ok() ||
      !visibility.ok()) {
    return;
  }
  // Generation 0 (a few members of it): valid genomes of the species.
  for (const evolution::Offspring& o : evolution::RandomGeneration(
           (*species)->gene_count, std::min(request.size(), 8),
           request.seed())) {
    FUZZ_CHECK(sim::ValidateGenes(**species, o.genes).ok());
  }
  storage::PopulationRecord record;
  record.id = 1;
  record.display_name = request.display_name();
  record.species = request.species();
  record.size = request.size();
  record.settings = *settings;
  record.breeding = *breeding;
  record.fitness = *fitness;
  record.visibility = *visibility;
  v1::Population population;
  service::PopulationToProto(record, {}, v1::IDLE, &population);
  FUZZ_CHECK(population.display_name() == request.display_name());
  FUZZ_CHECK(service::FitnessFromProto(population.fitness()).ok());
}

void FuzzSubmitGenomes(const v1::SubmitGenomesRequest& request) {
  CheckName(request.population(), 'p');
  sim::Settings short_run;
  short_run.duration_s = 0.5;
  for (const sim::Species* species : sim::AllSpecies()) {
    for (int i = 0; i < std::min(request.genomes_size(), 16); ++i) {
      const std::vector<double> genes =
          service::GenesFromProto(request.genomes(i).genes());
      if (!sim::ValidateGenes(*species, genes).ok()) continue;
      absl::StatusOr<sim::Evaluation> e =
          sim::Evaluate(species->name, genes, short_run);
      FUZZ_CHECK(e.ok() || absl::IsInternal(e.status()));
      if (e.ok()) CheckEvaluation(*e, short_run, false);
    }
  }
}

// Genes from the request's bytes, made valid (for the children operators).
std::vector<double> SomeGenes(uint64_t seed, int count) {
  evolution::RandomStream stream(seed);
  return evolution::RandomGenes(count, &stream);
}

void CheckChildren(const std::vector<double>& a, const std::vector<double>& b,
                   const evolution::BreedingSettings& breeding, uint64_t seed,
                   int count, bool cross) {
  const sim::Species& walker = sim::Walker2dSpecies();
  for (int i = 0; i < count; ++i) {
    evolution::RandomStream stream(seed + static_cast<uint64_t>(i));
    std::vector<double> genes =
        cross ? evolution::Crossover(a, b, breeding.crossover, &stream) : a;
    evolution::Mutate(breeding.mutation_rate, breeding.mutation_sigma, &stream,
                      &genes);
    FUZZ_CHECK(sim::ValidateGenes(walker, genes).ok());
  }
}

void FuzzMutate(const v1::MutateRequest& request) {
  CheckName(request.parent(), 'g');
  absl::StatusOr<evolution::BreedingSettings> breeding =
      CheckBreeding(request.breeding(), 100);
  if (!breeding.ok()) return;
  const int count = std::clamp(request.count(), 1, kMaxChildren);
  CheckChildren(SomeGenes(request.seed(), 17), {}, *breeding, request.seed(),
                count, false);
}

void FuzzCrossover(const v1::CrossoverRequest& request) {
  for (const std::string& parent : request.parents()) CheckName(parent, 'g');
  absl::StatusOr<evolution::BreedingSettings> breeding =
      CheckBreeding(request.breeding(), 100);
  if (!breeding.ok()) return;
  const int count = std::clamp(request.count(), 1, kMaxChildren);
  CheckChildren(SomeGenes(request.seed(), 17),
                SomeGenes(request.seed() ^ 0x5bd1e995, 17), *breeding,
                request.seed(), count, true);
}

void FuzzListGenomes(const v1::ListGenomesRequest& request) {
  CheckName(request.population(), 'p');
  if (!request.after().empty()) CheckName(request.after(), 'g');
  if (request.state() != v1::EVALUATION_STATE_UNSPECIFIED) {
    absl::StatusOr<storage::GenomeState> state =
        service::StateFromProto(request.state());
    if (state.ok())
      FUZZ_CHECK(service::StateToProto(*state) == request.state());
  }
  CheckPageToken(request.page_token(), kGenomesQuery);
}

// GetTrace: the population's settings with the request's frame rate.
void FuzzGetTrace(const v1::GetTraceRequest& request) {
  CheckName(request.genome(), 'g');
  sim::Settings settings;
  settings.duration_s = 0.25;
  if (request.has_frame_rate()) settings.frame_rate = request.frame_rate();
  if (!sim::ValidateSettings(settings).ok()) return;
  absl::StatusOr<sim::Evaluation> e =
      sim::Evaluate("walker2d", SomeGenes(request.frames_per_chunk(), 17),
                    settings, {.record_trace = true});
  FUZZ_CHECK(e.ok() || absl::IsInternal(e.status()));
  if (e.ok()) CheckEvaluation(*e, settings, true);
}

template <typename Message>
bool Parse(const uint8_t* data, size_t size, Message* message) {
  return message->ParseFromArray(data, static_cast<int>(size));
}

// The request types, by the first byte (modulo their count).
void FuzzOne(uint8_t kind, const uint8_t* data, size_t size) {
  switch (kind % 16) {
#define EVO_FUZZ_CASE(n, Type, body) \
  case n: {                          \
    v1::Type r;                      \
    if (Parse(data, size, &r)) body; \
    return;                          \
  }
    EVO_FUZZ_CASE(0, EvaluateRequest, FuzzEvaluate(r))
    EVO_FUZZ_CASE(1, CreatePopulationRequest, FuzzCreatePopulation(r))
    EVO_FUZZ_CASE(2, GetPopulationRequest, CheckName(r.name(), 'p'))
    EVO_FUZZ_CASE(3, ListPopulationsRequest,
                  CheckPageToken(r.page_token(), kPopulationsQuery))
    EVO_FUZZ_CASE(4, DeletePopulationRequest, CheckName(r.name(), 'p'))
    EVO_FUZZ_CASE(5, SubmitGenomesRequest, FuzzSubmitGenomes(r))
    EVO_FUZZ_CASE(6, GetGenomeRequest, CheckName(r.name(), 'g'))
    EVO_FUZZ_CASE(7, ListGenomesRequest, FuzzListGenomes(r))
    EVO_FUZZ_CASE(8, GetLineageRequest, CheckName(r.genome(), 'g'))
    EVO_FUZZ_CASE(9, MutateRequest, FuzzMutate(r))
    EVO_FUZZ_CASE(10, CrossoverRequest, FuzzCrossover(r))
    EVO_FUZZ_CASE(11, EvolveRequest, CheckName(r.population(), 'p'))
    EVO_FUZZ_CASE(12, GetTraceRequest, FuzzGetTrace(r))
    EVO_FUZZ_CASE(13, CreateSessionRequest, {
      CheckName(r.population(), 'p');
      evolution::BreedingSettings b;
      if (r.has_vote_weight()) b.vote_weight = r.vote_weight();
      (void)evolution::ValidateBreedingSettings(b, 12);
    })
    EVO_FUZZ_CASE(14, VoteRequest, {
      CheckName(r.session(), 's');
      CheckName(r.genome(), 'g');
    })
    EVO_FUZZ_CASE(15, ListBroodRequest, {
      CheckName(r.session(), 's');
      CheckPageToken(r.page_token(), kBroodQuery);
    })
#undef EVO_FUZZ_CASE
  }
}

}  // namespace
}  // namespace evo::fuzz

// Protobuf logs every string field that is not UTF-8; at thousands of inputs a
// second that is only noise (and slows the run down).
extern "C" int LLVMFuzzerInitialize(int* /*argc*/, char*** /*argv*/) {
  google::protobuf::SetLogHandler(nullptr);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  evo::fuzz::FuzzOne(data[0], data + 1, size - 1);
  return 0;
}
