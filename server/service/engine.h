// The evaluation and evolution engine of evod.
//
// - A durable queue: genomes are pending in the store until a worker has
// evaluated
//   them; the engine's in-memory queues are only a cache of that, rebuilt from
//   the store at Start() (so after a crash, unfinished evaluations run again).
// - A worker pool: each worker takes a batch of one population's pending
// genomes
//   (populations take turns, so a huge population cannot starve a small one),
//   marks them running, evaluates them and records the outcomes.
// - Evolution: when a population's newest generation is fully evaluated and its
//   target lies beyond it, the engine breeds the next generation (one atomic
//   store transaction) and queues it. Breeding depends only on the stored
//   generation, the population's seed and settings, so lineages do not depend
//   on the worker count or on restarts.
// - Progress: every change to a population bumps its version; streams wait on
// it.
// - A full disk stalls the engine, it does not lose work: outcomes and bred
//   generations that cannot be written are retried until there is space (or
//   the engine stops; the genomes are then still pending in the store and run
//   again at the next start), so a run resumes by itself.
// - Several coordinators on one database (EngineOptions::coordination): the
//   engine drives only the populations whose lease it holds
//   (storage/coordination.h). It claims a population's lease when the API
//   gives it work (Enqueue, Kick), takes over the populations of a
//   coordinator whose leases expired, renews its own every third of the
//   lease time, and releases those idle for a lease time. Work that another
//   coordinator's API calls give a population held here, and every change
//   made elsewhere, arrive through the change feed: the engine bumps the
//   population's version (so watch streams see it) and, when it holds the
//   lease, queues the new pending genomes and breeds when due. A lease lost
//   (the store refuses the engine's writes with ABORTED) drops the
//   population's queued work here; the new holder evaluates it again, with
//   the same results.
//
// Thread-safe. The store and evaluator are borrowed and must outlive the
// engine.
#ifndef EVO_SERVER_SERVICE_ENGINE_H_
#define EVO_SERVER_SERVICE_ENGINE_H_

#include <atomic>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "server/evolution/gait_map.h"
#include "server/service/evaluator.h"
#include "server/storage/coordination.h"
#include "server/storage/store.h"

namespace evo::service {

struct EngineOptions {
  int workers = 1;      // evaluation threads, >= 1
  int batch_size = 32;  // genomes a worker takes at a time
  // Workers run at this nice increment (Linux, per thread), so API calls get a
  // core at once even while every worker is busy evaluating.
  int worker_nice = 10;
  // Non-null: share the store with other coordinators under leases (see
  // above). Borrowed; must outlive the engine.
  storage::Coordination* coordination = nullptr;
};

struct EngineStats {
  int workers = 0;
  int busy_workers = 0;
  int64_t queued = 0;  // waiting or being evaluated
  int64_t evaluations_total = 0;
  double evaluations_per_second = 0;  // over the last 10 s
  // evaluations_total by species (the populations' genomes evaluated).
  std::map<std::string, int64_t> evaluations_by_species;
  std::optional<FleetStatus> fleet;  // Evaluator::Fleet()
  // With coordination: this coordinator's name and the leases it holds.
  std::optional<std::pair<std::string, int64_t>> shared;
};

class Engine {
 public:
  Engine(storage::Store* store, Evaluator* evaluator, EngineOptions options);
  ~Engine();  // Stop()s.
  Engine(const Engine&) = delete;
  Engine& operator=(const Engine&) = delete;

  // Rebuilds the queues from the store, resumes every population whose
  // evolution was under way, and starts the workers.
  absl::Status Start();
  // Stops taking work and cancels the evaluator (Evaluator::Cancel); in-flight
  // batches finish and what they evaluated is recorded, queued genomes (and
  // any a cancelled evaluator did not evaluate) stay pending in the store.
  // Wakes every waiter. Idempotent.
  void Stop();
  bool stopping() const { return stopping_.load(); }

  // Queues stored, pending genomes of `population` for evaluation.
  void Enqueue(const storage::PopulationRecord& population,
               const std::vector<storage::GenomeRecord>& genomes);
  // Breeds the population's next generation now if it is due (after a target
  // change), and wakes its watchers.
  absl::Status Kick(int64_t population_id);
  // Wakes the population's watchers after a change made outside the engine
  // (a vote, a member joining: WatchSession waits on the same counter).
  void Touch(int64_t population_id) { Bump(population_id); }
  // Drops a deleted population's queued work and wakes its watchers.
  void Forget(int64_t population_id);

  // The population's change counter, and a wait for it to pass `seen`. Returns
  // false on timeout or when the engine stops. With coordination, changes
  // made by other coordinators count too.
  uint64_t Version(int64_t population_id);
  bool WaitForChange(int64_t population_id, uint64_t seen,
                     absl::Duration timeout);
  // Waits until the population has no genome queued or being evaluated (its
  // run has ended, or is between a generation's last outcome and the next
  // generation), or `timeout` passes, or the engine stops. True when it has
  // none. With coordination, a population driven by another coordinator is
  // never seen idle here: the wait lasts `timeout` (or until the engine
  // stops), and returns false.
  bool WaitForIdle(int64_t population_id, absl::Duration timeout);

  EngineStats Stats();

 private:
  struct Job {
    int64_t genome_id;
    int64_t population_id;
    storage::FitnessMetric fitness;
    EvaluationRequest request;
  };

  void WorkerLoop();
  std::vector<Job> TakeBatch();
  void RunBatch(std::vector<Job> batch);
  // Puts jobs the evaluator did not evaluate (one population's, taken by one
  // batch) back at the front of their queue, unless the engine stops.
  void Requeue(std::vector<Job> jobs);
  absl::Status AdvanceIfDue(int64_t population_id);
  // Runs `write` until it returns anything but RESOURCE_EXHAUSTED (disk full)
  // or UNAVAILABLE (the database unreachable: a PostgreSQL restart), or the
  // engine stops, waiting 50 ms, 100 ms, ... up to 2 s between tries; logs
  // the first failure and the recovery. Safe to repeat: outcomes are stored
  // again with the same values, and a breeding re-reads the population first.
  absl::Status RetryWhileStoreDown(const std::string& what,
                                   const std::function<absl::Status()>& write);
  void Bump(int64_t population_id);
  void CountEvaluations(int64_t n, const std::string& species);
  // "evod: what: status" on standard error.
  static void LogError(const std::string& what, const absl::Status& status);

  // Several coordinators (engine_coordination.cc); only with coordination.
  bool Holds(int64_t population_id);
  // Claims the population's lease and, when it is ours, catches up with the
  // store (Resync). Logs its errors.
  void Adopt(int64_t population_id);
  // Queues the population's unfinished genomes not queued or running here,
  // and breeds if due.
  absl::Status Resync(int64_t population_id);
  // Enqueue, unless outcomes of the population were recorded since
  // recordings_ was `recordings` (then false, and nothing is queued).
  bool EnqueueIfUnchanged(const storage::PopulationRecord& population,
                          const std::vector<storage::GenomeRecord>& genomes,
                          std::optional<uint64_t> recordings);
  // Forgets the population's work here, and its lease (lost, or the
  // population deleted).
  void Drop(int64_t population_id);
  // Renews the leases in use, releases idle ones, drops lost ones and claims
  // orphans (queued for Resync in `dirty`).
  void RenewLeases(std::set<int64_t>* dirty);
  void CoordinateLoop();
  absl::Status StartShared();
  // Whether `status` is a shared store's fence: the lease is another's.
  bool LeaseLost(const absl::Status& status) const {
    return options_.coordination != nullptr && absl::IsAborted(status);
  }

  storage::Store* const store_;
  Evaluator* const evaluator_;
  const EngineOptions options_;
  std::atomic<bool> stopping_{false};
  std::atomic<int> busy_{0};
  std::vector<std::thread> workers_;

  absl::Mutex mu_;
  absl::CondVar work_ready_;
  absl::CondVar changed_;
  std::map<int64_t, std::deque<Job>> queues_ ABSL_GUARDED_BY(mu_);
  std::deque<int64_t> turns_
      ABSL_GUARDED_BY(mu_);  // populations with queued work
  std::map<std::string, int64_t> evaluations_by_species_ ABSL_GUARDED_BY(mu_);
  int64_t queued_ ABSL_GUARDED_BY(mu_) = 0;
  int64_t running_ ABSL_GUARDED_BY(mu_) = 0;
  // Per population: genomes queued or being evaluated. Every unfinished genome
  // in the store is in the queues (Start() and every insert enqueue them), so
  // while this is above zero the newest generation cannot be complete and the
  // store need not be asked.
  std::map<int64_t, int64_t> outstanding_ ABSL_GUARDED_BY(mu_);
  std::map<int64_t, uint64_t> versions_ ABSL_GUARDED_BY(mu_);
  // With coordination: the leases held, when each population last had work
  // here, and per population the genome ids queued or being evaluated here
  // (so that a Resync queues each once).
  std::set<int64_t> held_ ABSL_GUARDED_BY(mu_);
  std::map<int64_t, absl::Time> last_active_ ABSL_GUARDED_BY(mu_);
  std::map<int64_t, std::set<int64_t>> known_ ABSL_GUARDED_BY(mu_);
  // Per population, how many times outcomes were recorded here: a Resync
  // whose snapshot of the unfinished genomes is older than a recording may
  // hold genomes just evaluated, and reads again (EnqueueIfUnchanged).
  std::map<int64_t, uint64_t> recordings_ ABSL_GUARDED_BY(mu_);
  int claiming_ ABSL_GUARDED_BY(mu_) = 0;  // Adopt()s between check and claim
  std::thread coordinator_;
  int64_t evaluations_total_ ABSL_GUARDED_BY(mu_) = 0;
  // Evaluations per second over the last kRateWindow seconds, by whole second.
  std::deque<std::pair<int64_t, int64_t>> per_second_ ABSL_GUARDED_BY(mu_);
};

// A genome to breed from, taken from the store, for the evolution module.
evolution::Candidate CandidateFrom(const storage::GenomeRecord& genome);

// The fitness of an evaluation under a population's metric.
double FitnessOf(const sim::Evaluation& evaluation,
                 storage::FitnessMetric metric);

// A genome's value of a gait map measure.
double MeasureOf(const storage::Metrics& metrics, storage::GaitMeasure measure);

// A stored grid axis as the evolution module's.
evolution::GaitAxis GaitAxisOf(const storage::GaitAxisRecord& axis);

// The store-facing breeder: the next generation of `population` from its done
// genomes (or, should every genome have failed, a fresh random generation).
absl::StatusOr<std::vector<storage::NewGenome>> BreedNext(
    const storage::PopulationRecord& population,
    const std::vector<storage::GenomeRecord>& done);

}  // namespace evo::service

#endif  // EVO_SERVER_SERVICE_ENGINE_H_
