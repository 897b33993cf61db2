// The engine beside other coordinators on one database (engine.h: "Several
// coordinators"): leases, the change feed, and catching up with the store.
#include <algorithm>
#include <cstdio>
#include <iterator>
#include <set>
#include <vector>

#include "absl/strings/str_cat.h"
#include "server/service/engine.h"

namespace evo::service {
namespace {

// The change feed's longest wait, so that leases are renewed on time and a
// stop is seen soon.
constexpr absl::Duration kFeedWait = absl::Milliseconds(200);

}  // namespace

absl::Status Engine::StartShared() {
  // Our populations are those with work whose lease is free or expired: the
  // ones a stopped coordinator released, or a dead one's after expiry.
  // CoordinateLoop's first round catches them up with the store.
  absl::StatusOr<std::vector<int64_t>> claimed =
      options_.coordination->ClaimOrphans();
  if (!claimed.ok()) return claimed.status();
  {
    absl::MutexLock lock(&mu_);
    held_.insert(claimed->begin(), claimed->end());
  }
  for (int i = 0; i < std::max(1, options_.workers); ++i) {
    workers_.emplace_back([this] { WorkerLoop(); });
  }
  coordinator_ = std::thread([this] { CoordinateLoop(); });
  return absl::OkStatus();
}

bool Engine::Holds(int64_t population_id) {
  absl::MutexLock lock(&mu_);
  return held_.count(population_id) > 0;
}

void Engine::Adopt(int64_t population_id) {
  // A stopping engine claims nothing: Stop() releases every lease once the
  // claims in flight are done, so none outlives it.
  {
    absl::MutexLock lock(&mu_);
    if (stopping_.load()) return;
    ++claiming_;
  }
  absl::StatusOr<bool> ours = options_.coordination->Claim(population_id);
  {
    absl::MutexLock lock(&mu_);
    --claiming_;
    if (claiming_ == 0) changed_.SignalAll();
  }
  if (stopping_.load()) return;  // Stop() releases it
  if (!ours.ok()) {
    // The lease's holder, or the next orphan claim, picks the work up.
    LogError(absl::StrCat("claiming population ", population_id),
             ours.status());
    return;
  }
  if (!*ours) return;  // another coordinator drives it (and hears of this)
  {
    absl::MutexLock lock(&mu_);
    held_.insert(population_id);
    last_active_[population_id] = absl::Now();
  }
  const absl::Status resynced = Resync(population_id);
  if (!resynced.ok()) {
    LogError(absl::StrCat("catching up with population ", population_id),
             resynced);
  }
}

absl::Status Engine::Resync(int64_t population_id) {
  absl::StatusOr<storage::PopulationRecord> population =
      store_->GetPopulation(population_id);
  if (absl::IsNotFound(population.status())) {
    Drop(population_id);
    return absl::OkStatus();
  }
  if (!population.ok()) return population.status();
  // The unfinished genomes, read again while outcomes were recorded here
  // meanwhile: a snapshot taken before a batch's outcomes were stored still
  // lists that batch, which is no longer known here once stored, and would be
  // queued and evaluated a second time.
  bool queued = false;
  for (int attempt = 0; attempt < 100 && !queued; ++attempt) {
    uint64_t recordings = 0;
    {
      absl::MutexLock lock(&mu_);
      recordings = recordings_[population_id];
    }
    absl::StatusOr<std::vector<storage::GenomeRecord>> unfinished =
        store_->ListUnfinished(population_id);
    if (!unfinished.ok()) return unfinished.status();
    if (!Holds(population_id)) return absl::OkStatus();  // lost meanwhile
    // Skips those queued or running here.
    queued = EnqueueIfUnchanged(*population, *unfinished, recordings);
  }
  if (!queued) {
    return absl::UnavailableError(
        "outcomes kept arriving while reading the unfinished genomes");
  }
  absl::Status advanced = AdvanceIfDue(population_id);
  Bump(population_id);
  return advanced;
}

void Engine::Drop(int64_t population_id) {
  bool had = false;
  {
    absl::MutexLock lock(&mu_);
    had = held_.count(population_id) > 0;
  }
  Forget(population_id);  // queues, counts, lease and version
  if (had) {
    std::fprintf(stderr,
                 "evod: population %lld is driven by another coordinator "
                 "now; its work here is dropped\n",
                 static_cast<long long>(population_id));
  }
}

void Engine::RenewLeases(std::set<int64_t>* dirty) {
  const absl::Time idle_since =
      absl::Now() - options_.coordination->lease_time();
  std::vector<int64_t> keep;
  std::vector<int64_t> held;
  {
    absl::MutexLock lock(&mu_);
    held.assign(held_.begin(), held_.end());
    for (const int64_t id : held_) {
      const auto active = last_active_.find(id);
      const bool busy =
          outstanding_.count(id) > 0 ||
          (active != last_active_.end() && active->second > idle_since);
      if (busy) keep.push_back(id);
    }
  }
  absl::StatusOr<std::vector<int64_t>> ours =
      options_.coordination->Renew(keep);
  if (!ours.ok()) {
    // The store's fence keeps writes safe meanwhile; try again next time.
    LogError("renewing this coordinator's leases", ours.status());
    return;
  }
  std::vector<int64_t> gone;  // held but no longer ours (or released)
  std::set_difference(held.begin(), held.end(), ours->begin(), ours->end(),
                      std::back_inserter(gone));
  std::vector<int64_t> lost;  // of those, the ones we meant to keep
  std::set_intersection(gone.begin(), gone.end(), keep.begin(), keep.end(),
                        std::back_inserter(lost));
  for (const int64_t id : lost) Drop(id);
  {
    absl::MutexLock lock(&mu_);
    for (const int64_t id : gone) {
      // Released idle: nothing queued; the next work claims it again.
      held_.erase(id);
      last_active_.erase(id);
    }
  }
  absl::StatusOr<std::vector<int64_t>> claimed =
      options_.coordination->ClaimOrphans();
  if (!claimed.ok()) {
    LogError("taking over expired leases", claimed.status());
    return;
  }
  absl::MutexLock lock(&mu_);
  for (const int64_t id : *claimed) {
    held_.insert(id);
    last_active_[id] = absl::Now();
    dirty->insert(id);
  }
}

void Engine::CoordinateLoop() {
  const absl::Duration renewal = options_.coordination->lease_time() / 3;
  absl::Time next_renewal = absl::Now() + renewal;
  std::set<int64_t> dirty;  // held populations to catch up with: all, first
  {
    absl::MutexLock lock(&mu_);
    dirty.insert(held_.begin(), held_.end());
  }
  bool feed_down = false;
  while (!stopping_.load()) {
    const absl::Duration wait =
        std::clamp(next_renewal - absl::Now(), absl::ZeroDuration(), kFeedWait);
    absl::StatusOr<storage::Changes> changes =
        options_.coordination->WaitForChanges(wait);
    if (!changes.ok()) {
      if (!feed_down)
        LogError("following other coordinators", changes.status());
      feed_down = true;
      absl::SleepFor(std::min(wait, absl::Milliseconds(100)));
    } else {
      feed_down = false;
      absl::MutexLock lock(&mu_);
      if (changes->everything) {
        // Missed changes: every watcher looks again, every lease catches up.
        for (auto& [id, version] : versions_) ++version;
        dirty.insert(held_.begin(), held_.end());
      }
      for (const int64_t id : changes->populations) {
        ++versions_[id];
        if (held_.count(id) > 0) dirty.insert(id);
      }
      changed_.SignalAll();
      // A coordinator stopped: take its work over now.
      if (changes->released) next_renewal = absl::Now();
    }
    if (stopping_.load()) break;
    if (absl::Now() >= next_renewal) {
      RenewLeases(&dirty);
      next_renewal = absl::Now() + renewal;
    }
    std::set<int64_t> later;  // the store was unreachable: next time
    for (const int64_t id : dirty) {
      if (stopping_.load()) break;
      const absl::Status resynced = Resync(id);
      if (absl::IsUnavailable(resynced) ||
          absl::IsResourceExhausted(resynced)) {
        later.insert(id);
      } else if (!resynced.ok()) {
        LogError(absl::StrCat("catching up with population ", id), resynced);
      }
    }
    dirty = std::move(later);
  }
}

}  // namespace evo::service
