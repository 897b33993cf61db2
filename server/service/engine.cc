#include "server/service/engine.h"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <set>
#include <utility>

#include "absl/strings/str_cat.h"
#include "server/sim/species.h"

namespace evo::service {
namespace {

constexpr int64_t kRateWindowSeconds = 10;
constexpr int kPopulationPage = 500;

// What is stored of a genome's evaluation under its population's metric.
storage::EvaluationOutcome OutcomeOf(
    int64_t genome_id, storage::FitnessMetric metric,
    const absl::StatusOr<sim::Evaluation>& result) {
  storage::EvaluationOutcome o;
  o.genome_id = genome_id;
  o.ok = result.ok();
  if (!o.ok) {
    o.error = std::string(result.status().message());
    return o;
  }
  o.fitness = FitnessOf(*result, metric);
  o.displacement = result->displacement;
  o.distance = result->distance;
  o.head_height = result->head_height;
  o.upright_displacement = result->upright_displacement;
  o.motor_clock = result->motor_clock;
  o.path_error = result->path_error;
  o.trace_hash = result->trace_hash;
  return o;
}

}  // namespace

void Engine::LogError(const std::string& what, const absl::Status& status) {
  std::fprintf(stderr, "evod: %s: %s\n", what.c_str(),
               status.ToString().c_str());
}

absl::Status Engine::RetryWhileStoreDown(
    const std::string& what, const std::function<absl::Status()>& write) {
  absl::Duration backoff = absl::Milliseconds(50);
  bool waited = false;
  for (;;) {
    const absl::Status status = write();
    const bool down =
        absl::IsResourceExhausted(status) || absl::IsUnavailable(status);
    if (!down || stopping_.load()) {
      if (waited && status.ok()) {
        std::fprintf(stderr, "evod: %s: done, the store takes writes again\n",
                     what.c_str());
      }
      return status;
    }
    if (!waited) {
      LogError(absl::StrCat(what, absl::IsUnavailable(status)
                                      ? " (retrying until the database is back)"
                                      : " (retrying until there is space)"),
               status);
      waited = true;
    }
    // Stop-aware: Stop() interrupts the wait within 50 ms.
    const absl::Time until = absl::Now() + backoff;
    while (!stopping_.load() && absl::Now() < until) {
      absl::SleepFor(std::min(absl::Milliseconds(50), until - absl::Now()));
    }
    backoff = std::min(backoff * 2, absl::Seconds(2));
  }
}

evolution::Candidate CandidateFrom(const storage::GenomeRecord& genome) {
  evolution::Candidate c;
  c.id = genome.id;
  c.genes = genome.genes;
  c.fitness = genome.fitness;
  c.points = genome.points;  // votes (storage fills them for breeding)
  c.picked = genome.picked;
  return c;
}

double FitnessOf(const sim::Evaluation& e, storage::FitnessMetric metric) {
  switch (metric) {
    case storage::FitnessMetric::kDistance:
      return e.distance;
    case storage::FitnessMetric::kHeadHeight:
      return e.head_height;
    case storage::FitnessMetric::kUprightDisplacement:
      return e.upright_displacement;
    case storage::FitnessMetric::kFollowPath:
      return -e.path_error;
    default:
      return e.displacement;
  }
}

double MeasureOf(const storage::Metrics& m, storage::GaitMeasure measure) {
  switch (measure) {
    case storage::GaitMeasure::kDistance:
      return m.distance;
    case storage::GaitMeasure::kHeadHeight:
      return m.head_height;
    case storage::GaitMeasure::kUprightDisplacement:
      return m.upright_displacement;
    case storage::GaitMeasure::kMotorClock:
      return m.motor_clock;
    default:
      return m.displacement;
  }
}

evolution::GaitAxis GaitAxisOf(const storage::GaitAxisRecord& axis) {
  return {axis.min, axis.max, axis.bins};
}

absl::StatusOr<std::vector<storage::NewGenome>> BreedNext(
    const storage::PopulationRecord& population,
    const std::vector<storage::GenomeRecord>& done) {
  absl::StatusOr<const sim::Species*> species =
      sim::FindSpecies(population.species);
  if (!species.ok()) return species.status();
  const int64_t generation = population.generation + 1;
  std::vector<storage::NewGenome> next;
  if (done.empty()) {
    // Every member failed: start again from random genomes, from this
    // generation's own streams (so it is as reproducible as any other
    // generation).
    for (int i = 0; i < population.size; ++i) {
      const uint64_t seed =
          evolution::StreamSeed(population.seed, generation, i);
      evolution::RandomStream stream(seed);
      next.push_back({generation,
                      i,
                      evolution::RandomGenes((*species)->gene_count, &stream),
                      evolution::Origin::kRandom,
                      {},
                      seed,
                      ""});
    }
    return next;
  }
  std::vector<evolution::Candidate> candidates;
  candidates.reserve(done.size());
  for (const storage::GenomeRecord& g : done)
    candidates.push_back(CandidateFrom(g));
  absl::StatusOr<std::vector<evolution::Offspring>> offspring;
  if (population.map_elites.has_value()) {
    // MAP-Elites: this generation holds the archive (the last one's elites
    // and children), so its done members are all there is to place.
    const storage::MapElitesGrid& grid = *population.map_elites;
    std::vector<std::pair<double, double>> measures;
    measures.reserve(done.size());
    for (const storage::GenomeRecord& g : done) {
      measures.emplace_back(MeasureOf(g, grid.x.measure),
                            MeasureOf(g, grid.y.measure));
    }
    offspring = evolution::BreedMapElites(
        candidates, measures, GaitAxisOf(grid.x), GaitAxisOf(grid.y),
        population.size, population.breeding, population.seed, generation);
  } else {
    offspring = evolution::BreedGeneration(candidates, population.size,
                                           population.breeding, population.seed,
                                           generation);
  }
  if (!offspring.ok()) return offspring.status();
  for (size_t i = 0; i < offspring->size(); ++i) {
    evolution::Offspring& o = (*offspring)[i];
    next.push_back({generation, static_cast<int>(i), std::move(o.genes),
                    o.origin, std::move(o.parents), o.seed, ""});
  }
  return next;
}

Engine::Engine(storage::Store* store, Evaluator* evaluator,
               EngineOptions options)
    : store_(store), evaluator_(evaluator), options_(options) {}

Engine::~Engine() { Stop(); }

absl::Status Engine::Start() {
  if (options_.coordination != nullptr) return StartShared();
  absl::StatusOr<std::vector<storage::GenomeRecord>> unfinished =
      store_->ListUnfinished();
  if (!unfinished.ok()) return unfinished.status();
  std::map<int64_t, std::vector<storage::GenomeRecord>> by_population;
  for (storage::GenomeRecord& g : *unfinished) {
    by_population[g.population_id].push_back(std::move(g));
  }
  for (const auto& [id, genomes] : by_population) {
    absl::StatusOr<storage::PopulationRecord> population =
        store_->GetPopulation(id);
    if (!population.ok()) return population.status();
    Enqueue(*population, genomes);
  }
  for (int64_t after = 0;;) {
    absl::StatusOr<std::vector<storage::PopulationRecord>> page =
        store_->ListPopulations(after, kPopulationPage);
    if (!page.ok()) return page.status();
    for (const storage::PopulationRecord& p : *page) {
      absl::Status advanced = AdvanceIfDue(p.id);
      if (!advanced.ok()) return advanced;
    }
    if (page->size() < static_cast<size_t>(kPopulationPage)) break;
    after = page->back().id;
  }
  for (int i = 0; i < std::max(1, options_.workers); ++i) {
    workers_.emplace_back([this] { WorkerLoop(); });
  }
  return absl::OkStatus();
}

void Engine::Stop() {
  {
    absl::MutexLock lock(&mu_);
    if (stopping_.exchange(true)) return;
    work_ready_.SignalAll();
    changed_.SignalAll();
  }
  // A remote evaluator waiting on a lost fleet returns at once, UNAVAILABLE.
  evaluator_->Cancel();
  if (coordinator_.joinable()) coordinator_.join();
  for (std::thread& t : workers_) t.join();
  workers_.clear();
  // What the workers had is recorded: others may take over at once.
  if (options_.coordination != nullptr) {
    {
      absl::MutexLock lock(&mu_);
      while (claiming_ > 0) changed_.Wait(&mu_);
    }
    const absl::Status released = options_.coordination->ReleaseAll();
    if (!released.ok())
      LogError("releasing this coordinator's leases", released);
  }
}

void Engine::Enqueue(const storage::PopulationRecord& population,
                     const std::vector<storage::GenomeRecord>& genomes) {
  EnqueueIfUnchanged(population, genomes, std::nullopt);
}

bool Engine::EnqueueIfUnchanged(
    const storage::PopulationRecord& population,
    const std::vector<storage::GenomeRecord>& genomes,
    std::optional<uint64_t> recordings) {
  if (genomes.empty()) return true;
  // Shared: only the lease's holder queues; claiming it catches up with the
  // store, these genomes included.
  if (options_.coordination != nullptr && !Holds(population.id)) {
    Adopt(population.id);
    return true;
  }
  // FOLLOW_PATH: one compiled path shared by the population's requests. The
  // service validated it against the species before storing it, so a failure
  // here is a damaged store: the genomes stay pending rather than be scored
  // without their path.
  std::shared_ptr<const sim::CompiledPath> path;
  if (population.fitness == storage::FitnessMetric::kFollowPath) {
    absl::StatusOr<const sim::Species*> species =
        sim::FindSpecies(population.species);
    absl::StatusOr<std::shared_ptr<const sim::CompiledPath>> compiled =
        species.ok() ? sim::CompiledPath::Compile(population.fitness_path,
                                                  (*species)->dims)
                     : species.status();
    if (!compiled.ok()) {
      LogError(absl::StrCat("population ", population.id,
                            ": its stored fitness path"),
               compiled.status());
      return true;
    }
    path = *std::move(compiled);
  }
  absl::MutexLock lock(&mu_);
  if (recordings.has_value() && recordings_[population.id] != *recordings) {
    return false;
  }
  std::deque<Job>& queue = queues_[population.id];
  const bool was_empty = queue.empty();
  int64_t added = 0;
  for (const storage::GenomeRecord& g : genomes) {
    if (options_.coordination != nullptr) {
      if (!known_[population.id].insert(g.id).second) continue;
      last_active_[population.id] = absl::Now();
    }
    queue.push_back(Job{g.id, population.id, population.fitness,
                        EvaluationRequest{population.species, g.genes,
                                          population.settings, path}});
    ++added;
  }
  if (added == 0) {
    if (queue.empty()) queues_.erase(population.id);
    return true;
  }
  if (was_empty) turns_.push_back(population.id);
  queued_ += added;
  outstanding_[population.id] += added;
  work_ready_.SignalAll();
  return true;
}

absl::Status Engine::Kick(int64_t population_id) {
  if (options_.coordination != nullptr && !Holds(population_id)) {
    Adopt(population_id);  // breeds if due; if another holds it, it does
    Bump(population_id);
    return absl::OkStatus();
  }
  absl::Status status = AdvanceIfDue(population_id);
  Bump(population_id);
  return status;
}

void Engine::Forget(int64_t population_id) {
  {
    absl::MutexLock lock(&mu_);
    auto it = queues_.find(population_id);
    if (it != queues_.end()) {
      queued_ -= static_cast<int64_t>(it->second.size());
      queues_.erase(it);
    }
    outstanding_.erase(population_id);
    turns_.erase(std::remove(turns_.begin(), turns_.end(), population_id),
                 turns_.end());
    known_.erase(population_id);
    held_.erase(population_id);
    last_active_.erase(population_id);
  }
  Bump(population_id);
}

uint64_t Engine::Version(int64_t population_id) {
  absl::MutexLock lock(&mu_);
  return versions_[population_id];
}

bool Engine::WaitForChange(int64_t population_id, uint64_t seen,
                           absl::Duration timeout) {
  const absl::Time deadline = absl::Now() + timeout;
  absl::MutexLock lock(&mu_);
  while (!stopping_.load() && versions_[population_id] == seen) {
    if (changed_.WaitWithDeadline(&mu_, deadline)) break;  // timed out
  }
  return !stopping_.load() && versions_[population_id] != seen;
}

bool Engine::WaitForIdle(int64_t population_id, absl::Duration timeout) {
  const absl::Time deadline = absl::Now() + timeout;
  absl::MutexLock lock(&mu_);
  if (options_.coordination != nullptr && held_.count(population_id) == 0) {
    // Driven elsewhere, or not at all: nothing here to wait for but time.
    while (!stopping_.load() && !changed_.WaitWithDeadline(&mu_, deadline)) {
    }
    return false;
  }
  while (!stopping_.load() && outstanding_.count(population_id) > 0) {
    if (changed_.WaitWithDeadline(&mu_, deadline)) break;  // timed out
  }
  return outstanding_.count(population_id) == 0;
}

EngineStats Engine::Stats() {
  EngineStats stats;
  stats.workers = std::max(1, options_.workers);
  stats.busy_workers = busy_.load();
  stats.fleet = evaluator_->Fleet();
  const int64_t now = absl::ToUnixSeconds(absl::Now());
  absl::MutexLock lock(&mu_);
  stats.queued = queued_ + running_;
  stats.evaluations_total = evaluations_total_;
  stats.evaluations_by_species = evaluations_by_species_;
  if (options_.coordination != nullptr) {
    stats.shared.emplace(options_.coordination->name(),
                         static_cast<int64_t>(held_.size()));
  }
  int64_t recent = 0;
  for (const auto& [second, count] : per_second_) {
    if (second > now - kRateWindowSeconds) recent += count;
  }
  stats.evaluations_per_second =
      static_cast<double>(recent) / kRateWindowSeconds;
  return stats;
}

void Engine::WorkerLoop() {
  // Lower this thread's priority only (on Linux, nice applies per thread id).
  if (options_.worker_nice != 0) {
    setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)),
                options_.worker_nice);
  }
  for (;;) {
    std::vector<Job> batch = TakeBatch();
    if (batch.empty()) return;
    RunBatch(std::move(batch));
  }
}

// Populations take turns: each turn takes at most batch_size genomes of one
// population, which then goes to the back of the line if it has more.
std::vector<Engine::Job> Engine::TakeBatch() {
  absl::MutexLock lock(&mu_);
  while (!stopping_.load() && turns_.empty()) work_ready_.Wait(&mu_);
  if (stopping_.load()) return {};
  const int64_t population_id = turns_.front();
  turns_.pop_front();
  std::deque<Job>& queue = queues_[population_id];
  std::vector<Job> batch;
  // A full batch while there is plenty; near the end of a queue, an even share
  // per worker, so that the last genomes of a generation do not wait on one
  // worker while the others idle (a generation cannot be bred until all of it
  // is evaluated).
  const size_t workers = static_cast<size_t>(std::max(1, options_.workers));
  const size_t share = (queue.size() + workers - 1) / workers;
  const size_t take =
      std::min({queue.size(), share,
                static_cast<size_t>(std::max(1, options_.batch_size))});
  for (size_t i = 0; i < take; ++i) {
    batch.push_back(std::move(queue.front()));
    queue.pop_front();
  }
  if (queue.empty()) {
    queues_.erase(population_id);
  } else {
    turns_.push_back(population_id);
  }
  queued_ -= static_cast<int64_t>(batch.size());
  running_ += static_cast<int64_t>(batch.size());
  return batch;
}

void Engine::RunBatch(std::vector<Job> batch) {
  busy_.fetch_add(1);
  std::vector<int64_t> ids;
  std::vector<EvaluationRequest> requests;
  for (const Job& job : batch) {
    ids.push_back(job.genome_id);
    requests.push_back(job.request);
  }
  // Every job of a batch is of one population (TakeBatch).
  const int64_t population_id = batch.front().population_id;
  const std::string species = batch.front().request.species;
  absl::Status marked = store_->MarkRunning(ids);
  if (LeaseLost(marked)) {
    // Another coordinator drives the population now and evaluates these.
    {
      absl::MutexLock lock(&mu_);
      running_ -= static_cast<int64_t>(batch.size());
    }
    busy_.fetch_sub(1);
    Drop(population_id);
    return;
  }
  if (!marked.ok()) LogError("marking genomes running", marked);
  std::vector<absl::StatusOr<sim::Evaluation>> results =
      evaluator_->EvaluateBatch(requests);
  // What the evaluator did not evaluate (UNAVAILABLE: it was cancelled) is
  // not an outcome: it goes back to the front of its queue, or, when the
  // engine stops, stays pending in the store for the next start.
  std::vector<Job> unevaluated;
  std::vector<storage::EvaluationOutcome> outcomes;
  outcomes.reserve(batch.size());
  for (size_t i = 0; i < batch.size(); ++i) {
    if (absl::IsUnavailable(results[i].status())) {
      unevaluated.push_back(std::move(batch[i]));
      continue;
    }
    outcomes.push_back(
        OutcomeOf(batch[i].genome_id, batch[i].fitness, results[i]));
  }
  if (!unevaluated.empty()) Requeue(std::move(unevaluated));
  if (outcomes.empty()) {
    busy_.fetch_sub(1);
    return;
  }
  // The statistics drop before the outcomes are stored, so that once a
  // watcher sees the generation done in the store, GetServerStatus no longer
  // counts the batch as queued. The outstanding count drops only after: the
  // worker that takes it to zero breeds, and must find every outcome of the
  // generation stored (another worker's included).
  const auto recorded_count = static_cast<int64_t>(outcomes.size());
  {
    absl::MutexLock lock(&mu_);
    running_ -= recorded_count;
  }
  CountEvaluations(recorded_count, species);
  // Outcomes that cannot be stored for lack of space are kept and retried:
  // an evaluation is never thrown away for a full disk.
  absl::Status recorded = RetryWhileStoreDown(
      absl::StrCat("recording ", outcomes.size(), " outcomes of population ",
                   population_id),
      [&] { return store_->RecordOutcomes(outcomes); });
  if (LeaseLost(recorded)) {
    busy_.fetch_sub(1);
    Drop(population_id);
    return;
  }
  if (!recorded.ok()) LogError("recording outcomes", recorded);
  bool generation_may_be_complete = false;
  {
    absl::MutexLock lock(&mu_);
    if (options_.coordination != nullptr) {
      // Recorded (or, on another error, pending again in the store: a Resync
      // queues it again).
      auto known = known_.find(population_id);
      if (known != known_.end()) {
        for (const storage::EvaluationOutcome& o : outcomes) {
          known->second.erase(o.genome_id);
        }
      }
      ++recordings_[population_id];
      if (held_.count(population_id) > 0) {
        last_active_[population_id] = absl::Now();
      }
    }
    auto it = outstanding_.find(population_id);
    if (it != outstanding_.end()) {
      it->second -= recorded_count;
      generation_may_be_complete = it->second <= 0;
      if (generation_may_be_complete) outstanding_.erase(it);
    }
  }
  busy_.fetch_sub(1);
  if (generation_may_be_complete) {
    const std::string what = absl::StrCat("breeding population ", population_id);
    absl::Status advanced =
        RetryWhileStoreDown(what, [&] { return AdvanceIfDue(population_id); });
    if (!advanced.ok()) LogError(what, advanced);
  }
  Bump(population_id);
}

void Engine::Requeue(std::vector<Job> jobs) {
  absl::MutexLock lock(&mu_);
  running_ -= static_cast<int64_t>(jobs.size());
  if (stopping_.load()) return;  // pending in the store; Start() finds them
  const int64_t population_id = jobs.front().population_id;
  // A population forgotten meanwhile (deleted) gets nothing back.
  if (outstanding_.count(population_id) == 0) return;
  std::deque<Job>& queue = queues_[population_id];
  if (queue.empty()) turns_.push_front(population_id);
  for (auto job = jobs.rbegin(); job != jobs.rend(); ++job) {
    queue.push_front(std::move(*job));
  }
  queued_ += static_cast<int64_t>(jobs.size());
  work_ready_.SignalAll();
}

absl::Status Engine::AdvanceIfDue(int64_t population_id) {
  absl::StatusOr<storage::PopulationRecord> population =
      store_->GetPopulation(population_id);
  if (absl::IsNotFound(population.status())) return absl::OkStatus();
  if (!population.ok()) return population.status();
  if (population->target_generation <= population->generation)
    return absl::OkStatus();
  absl::StatusOr<storage::GenerationSummary> summary =
      store_->SummarizeGeneration(population_id, population->generation);
  if (!summary.ok()) return summary.status();
  if (summary->unfinished > 0) return absl::OkStatus();
  absl::StatusOr<std::vector<storage::GenomeRecord>> bred =
      store_->AdvanceGeneration(population_id, population->generation,
                                &BreedNext);
  if (LeaseLost(bred.status())) {
    Drop(population_id);  // the new holder breeds it
    return absl::OkStatus();
  }
  if (!bred.ok()) return bred.status();
  Enqueue(*population, *bred);
  return absl::OkStatus();
}

void Engine::Bump(int64_t population_id) {
  absl::MutexLock lock(&mu_);
  ++versions_[population_id];
  changed_.SignalAll();
}

void Engine::CountEvaluations(int64_t n, const std::string& species) {
  const int64_t now = absl::ToUnixSeconds(absl::Now());
  absl::MutexLock lock(&mu_);
  evaluations_total_ += n;
  evaluations_by_species_[species] += n;
  if (!per_second_.empty() && per_second_.back().first == now) {
    per_second_.back().second += n;
  } else {
    per_second_.emplace_back(now, n);
  }
  while (!per_second_.empty() &&
         per_second_.front().first <= now - kRateWindowSeconds) {
    per_second_.pop_front();
  }
}

}  // namespace evo::service
