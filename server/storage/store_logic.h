// Internal to server/storage: the store's logic, once for every backend.
//
// StoreLogic<Backend> implements every Store method: its checks, the order of
// its reads and writes, its errors and its session events. The Backend gives
// it transactions and the SQL:
//   * `typename Backend::Db`, a connection inside a transaction;
//   * `absl::Status Backend::Run(Access,
//   absl::FunctionRef<absl::Status(Db&)>)`,
//     which runs the function in one transaction of that kind and commits it.
//     A backend may run the function more than once (PostgreSQL retries a
//     transaction that lost a serialization conflict), so the functions below
//     only assign what they capture, never append to it;
//   * free functions of the backend's namespace taking `Db&` (LoadPopulation,
//     InsertGenome, ... : sqlite_statements.h lists them), found by
//     argument-dependent lookup at instantiation. Each has the same contract on
//     every backend.
// The method definitions are in store_logic_populations-inl.h and
// store_logic_sessions-inl.h.
#ifndef EVO_SERVER_STORAGE_STORE_LOGIC_H_
#define EVO_SERVER_STORAGE_STORE_LOGIC_H_

#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/functional/function_ref.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "server/base/status_macros.h"
#include "server/storage/store.h"
#include "server/storage/store_checks.h"

namespace evo::storage::internal {

// The kind of transaction a Store method needs.
enum class Access {
  kRead,       // one consistent snapshot, no writes
  kWrite,      // read-then-write, serialised with every other write
  kWriteBulk,  // a write of the engine's, which may wait behind kWrite ones
};

template <typename Backend>
class StoreLogic final : public Store {
 public:
  using Db = typename Backend::Db;

  explicit StoreLogic(std::unique_ptr<Backend> backend)
      : backend_(std::move(backend)) {}

  const Backend& backend() const { return *backend_; }

  using Store::AddGenomes;
  using Store::CreatePopulation;
  absl::StatusOr<PopulationRecord> CreatePopulation(
      const PopulationRecord& population,
      const std::vector<NewGenome>& generation0, const Quota& quota) override;
  absl::StatusOr<PopulationRecord> GetPopulation(int64_t id) override;
  using Store::ListPopulations;
  absl::StatusOr<std::vector<PopulationRecord>> ListPopulations(
      int64_t after_id, int limit, const std::string& viewer) override;
  absl::Status DeletePopulation(int64_t id) override;
  absl::StatusOr<PopulationRecord> AddTargetGenerations(
      int64_t id, int64_t generations) override;
  absl::StatusOr<PopulationRecord> CancelEvolution(int64_t id) override;
  absl::StatusOr<std::vector<GenomeRecord>> AddGenomes(
      int64_t population_id, const std::vector<NewGenome>& genomes,
      const Quota& quota) override;
  absl::StatusOr<GenomeRecord> GetGenome(int64_t id) override;
  absl::StatusOr<std::vector<GenomeRecord>> ListGenomes(
      const GenomeQuery& query) override;
  absl::StatusOr<int64_t> CountGenomes(const GenomeQuery& query) override;
  absl::StatusOr<int64_t> NewestGenomeId() override;
  absl::StatusOr<GenerationSummary> SummarizeGeneration(
      int64_t population_id, int64_t generation) override;
  absl::StatusOr<std::vector<GenerationSummary>> SummarizeGenerations(
      int64_t population_id, int64_t first_generation, int limit) override;
  absl::StatusOr<std::vector<GenomeRecord>> ListUnfinished() override;
  absl::StatusOr<std::vector<GenomeRecord>> ListUnfinished(
      int64_t population_id) override;
  absl::Status MarkRunning(const std::vector<int64_t>& genome_ids) override;
  absl::Status RecordOutcomes(
      const std::vector<EvaluationOutcome>& outcomes) override;
  absl::StatusOr<std::vector<GenomeRecord>> AdvanceGeneration(
      int64_t population_id, int64_t from_generation,
      const Breeder& breed) override;
  using Store::AdvanceNow;
  absl::StatusOr<std::vector<GenomeRecord>> AdvanceNow(
      int64_t population_id, int64_t expected_generation, const Breeder& breed,
      const std::string& actor, const Quota& quota) override;
  absl::StatusOr<std::vector<GenomeRecord>> ListAncestors(int64_t genome_id,
                                                          int depth) override;
  absl::StatusOr<UserRecord> AddUser(const std::string& name,
                                     const std::string& token_sha256) override;
  absl::Status RevokeUser(const std::string& name) override;
  absl::StatusOr<UserRecord> FindUserByTokenHash(
      const std::string& token_sha256) override;
  absl::StatusOr<SessionRecord> CreateSession(
      const SessionRecord& session) override;
  absl::StatusOr<SessionRecord> GetSession(int64_t id) override;
  absl::StatusOr<SessionRecord> FindSessionByJoinCode(
      const std::string& join_code) override;
  using Store::SetSessionMember;
  absl::StatusOr<SessionRecord> SetSessionMember(
      int64_t session_id, const SessionMember& member,
      const std::string& actor) override;
  absl::StatusOr<SessionRecord> JoinSessionByCode(
      const std::string& join_code, const std::string& user) override;
  absl::StatusOr<SessionRecord> SetSessionJoinCode(
      int64_t session_id, const std::string& join_code) override;
  absl::StatusOr<SessionRecord> RemoveSessionMember(
      int64_t session_id, const std::string& user,
      const std::string& actor) override;
  absl::Status DeleteSession(int64_t session_id) override;
  absl::StatusOr<std::vector<SessionRecord>> ListSessions(
      const std::string& member, int64_t after_id, int limit) override;
  absl::StatusOr<bool> IsSessionBreeder(int64_t population_id,
                                        const std::string& user) override;
  absl::StatusOr<bool> IsSessionMember(int64_t population_id,
                                       const std::string& user) override;
  absl::StatusOr<std::vector<SessionEvent>> ListSessionEvents(
      int64_t session_id, int64_t after_id, int limit) override;
  absl::StatusOr<int64_t> LastSessionEventId(int64_t session_id) override;
  absl::StatusOr<PopulationRecord> SetVisibility(
      int64_t population_id, Visibility visibility) override;
  absl::StatusOr<GalleryEntry> Publish(int64_t genome_id,
                                       const std::string& title,
                                       const std::string& publisher) override;
  absl::StatusOr<GalleryEntry> GetGalleryEntry(int64_t id) override;
  absl::StatusOr<std::vector<GalleryEntry>> ListGallery(
      int64_t before_id, int limit, const std::string& species) override;
  absl::StatusOr<std::optional<int64_t>> FindGalleryEntry(
      int64_t genome_id) override;
  absl::Status Unpublish(int64_t entry_id) override;
  absl::Status SetVote(int64_t session_id, int64_t genome_id,
                       const std::string& user, int value) override;
  absl::Status SetPick(int64_t session_id, int64_t genome_id,
                       const std::string& user, bool picked) override;
  absl::StatusOr<std::vector<Ballot>> ListBallots(int64_t population_id,
                                                  int64_t generation) override;
  absl::StatusOr<int64_t> CountUnfinished() override;
  absl::StatusOr<int64_t> CountUnfinishedByOwner(
      const std::string& owner) override;
  absl::StatusOr<int64_t> DatabaseSizeBytes() override;

 private:
  template <typename T>
  absl::StatusOr<T> Run(Access access,
                        absl::FunctionRef<absl::StatusOr<T>(Db&)> work) {
    std::optional<T> result;
    EVO_RETURN_IF_ERROR(backend_->Run(access, [&](Db& db) -> absl::Status {
      absl::StatusOr<T> value = work(db);
      if (!value.ok()) return value.status();
      result = *std::move(value);
      return absl::OkStatus();
    }));
    return *std::move(result);
  }
  template <typename T>
  absl::StatusOr<T> Read(absl::FunctionRef<absl::StatusOr<T>(Db&)> work) {
    return Run<T>(Access::kRead, work);
  }
  template <typename T>
  absl::StatusOr<T> Write(absl::FunctionRef<absl::StatusOr<T>(Db&)> work) {
    return Run<T>(Access::kWrite, work);
  }
  template <typename T>
  absl::StatusOr<T> WriteBulk(absl::FunctionRef<absl::StatusOr<T>(Db&)> work) {
    return Run<T>(Access::kWriteBulk, work);
  }
  absl::Status WriteStatus(absl::FunctionRef<absl::Status(Db&)> work) {
    return backend_->Run(Access::kWrite, work);
  }
  absl::Status WriteStatusBulk(absl::FunctionRef<absl::Status(Db&)> work) {
    return backend_->Run(Access::kWriteBulk, work);
  }

  std::unique_ptr<Backend> backend_;
};

}  // namespace evo::storage::internal

#include "server/storage/store_logic_populations-inl.h"  // IWYU pragma: export
#include "server/storage/store_logic_sessions-inl.h"     // IWYU pragma: export

#endif  // EVO_SERVER_STORAGE_STORE_LOGIC_H_
