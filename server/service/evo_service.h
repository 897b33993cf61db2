// The evo.v1.Evo gRPC service (sync API): validates requests, converts them to
// the domain (convert.h), and calls the store and the engine. Every error is a
// status whose message names the offending field; a failed request changes
// nothing.
//
// Every RPC first authenticates its caller (auth.h): UNAUTHENTICATED without a
// valid API token, unless ServiceOptions::require_auth is off (evod
// --insecure-no-auth). Every RPC that touches a population or genome then
// checks the caller against the population's owner and visibility (access.h):
// a private one of another user is NOT_FOUND, a public one read-only.
// Streams (Evolve, WatchEvolution, WatchSession, GetTrace) repeat both checks
// while open (stream_recheck.h), so a revoked token, a population made
// private or a removed member ends them within a second, with the status a
// new call would get.
//
// Quotas (RESOURCE_EXHAUSTED): a population's size may not exceed
// ServiceOptions::max_population_size; a request may not take a user's queued
// evaluations (unfinished genomes of the populations it owns; owner "" counts
// as one user) past max_queued_per_user, nor its populations past
// max_populations_per_user. The store checks the last two inside the write
// transaction itself (storage::Quota), so concurrent requests cannot all pass
// one check: exactly the requests that fit succeed. Evolve only checks that
// its next generation fits (its generations are bred later, by the engine,
// which is not held to the quota: a run under way always finishes).
//
// Thread-safe; the store and engine are borrowed and must outlive the service.
#ifndef EVO_SERVER_SERVICE_EVO_SERVICE_H_
#define EVO_SERVER_SERVICE_EVO_SERVICE_H_

#include <atomic>
#include <functional>
#include <string>
#include <utility>

#include "absl/time/time.h"
#include "evo/v1/evo.grpc.pb.h"
#include "server/base/status_macros.h"
#include "server/service/auth.h"
#include "server/service/call_log.h"
#include "server/service/engine.h"
#include "server/service/evaluation_gate.h"
#include "server/service/stream_recheck.h"
#include "server/storage/store.h"

namespace evo::service {

struct ServiceOptions {
  std::string version = "evod 0.1";
  int max_population_size = 100000;     // evod --max-population-size
  int max_queued_per_user = 100000;     // evod --max-queued-per-user
  int max_populations_per_user = 1000;  // evod --max-populations-per-user
  // Direct evaluations (Evaluate, BatchEvaluate): evaluation_gate.h.
  EvaluationGateOptions evaluations;
  // The most threads one BatchEvaluate stream evaluates on at once (each one
  // of its user's running evaluations); evod sets its --workers.
  int evaluation_threads = 2;
  // How long BatchEvaluate waits, once a request has arrived, for more to
  // fill a group (64) before evaluating what it has; a half-close ends the
  // wait. 0 (evod): a client sending one request at a time gets each answered
  // at once. evod evaluator sets 5 ms: coordinators send whole batches, which
  // are then evaluated in full lanes rather than in the pieces they arrive in.
  absl::Duration batch_linger = absl::ZeroDuration();
  // false: no token checks, every caller is anonymous (local single-user use).
  bool require_auth = true;
  // Told each authenticated caller, for its request log; may be null.
  CallLog* call_log = nullptr;
  // Non-empty (with require_auth): the TokenSha256 of the one token accepted,
  // instead of the store's users (evod evaluator --token-file; the store may
  // then be null, and only the direct evaluations may be called).
  std::string shared_token_sha256 = "";
};

// The first line of every RPC handler: authenticates the call (its
// ServerContext*) or returns the UNAUTHENTICATED status. EVO_AUTHENTICATE also
// names the Caller.
#define EVO_AUTHENTICATE(caller, context)                              \
  const absl::StatusOr<Caller> caller##_or = Authenticate(*(context)); \
  if (!caller##_or.ok()) return ToGrpc(caller##_or.status());          \
  const Caller& caller = *caller##_or
#define EVO_REQUIRE_AUTH(context)                                    \
  do {                                                               \
    const absl::Status evo_auth = Authenticate(*(context)).status(); \
    if (!evo_auth.ok()) return ToGrpc(evo_auth);                     \
  } while (false)

class EvoService final : public v1::Evo::Service {
 public:
  EvoService(storage::Store* store, Engine* engine,
             ServiceOptions options = {});

  grpc::Status Evaluate(grpc::ServerContext* context,
                        const v1::EvaluateRequest* request,
                        v1::EvaluateResponse* response) override;
  grpc::Status BatchEvaluate(
      grpc::ServerContext* context,
      grpc::ServerReaderWriter<v1::EvaluateResponse, v1::EvaluateRequest>*
          stream) override;
  grpc::Status CreatePopulation(grpc::ServerContext* context,
                                const v1::CreatePopulationRequest* request,
                                v1::Population* response) override;
  grpc::Status GetPopulation(grpc::ServerContext* context,
                             const v1::GetPopulationRequest* request,
                             v1::Population* response) override;
  grpc::Status ListPopulations(grpc::ServerContext* context,
                               const v1::ListPopulationsRequest* request,
                               v1::ListPopulationsResponse* response) override;
  grpc::Status ListGenerationStats(
      grpc::ServerContext* context,
      const v1::ListGenerationStatsRequest* request,
      v1::ListGenerationStatsResponse* response) override;
  grpc::Status DeletePopulation(
      grpc::ServerContext* context, const v1::DeletePopulationRequest* request,
      v1::DeletePopulationResponse* response) override;
  grpc::Status SubmitGenomes(grpc::ServerContext* context,
                             const v1::SubmitGenomesRequest* request,
                             v1::SubmitGenomesResponse* response) override;
  grpc::Status GetGenome(grpc::ServerContext* context,
                         const v1::GetGenomeRequest* request,
                         v1::Genome* response) override;
  grpc::Status ListGenomes(grpc::ServerContext* context,
                           const v1::ListGenomesRequest* request,
                           v1::ListGenomesResponse* response) override;
  grpc::Status StreamGenomes(
      grpc::ServerContext* context, const v1::ListGenomesRequest* request,
      grpc::ServerWriter<v1::ListGenomesResponse>* writer) override;
  grpc::Status GetLineage(grpc::ServerContext* context,
                          const v1::GetLineageRequest* request,
                          v1::GetLineageResponse* response) override;
  grpc::Status Mutate(grpc::ServerContext* context,
                      const v1::MutateRequest* request,
                      v1::MutateResponse* response) override;
  grpc::Status Crossover(grpc::ServerContext* context,
                         const v1::CrossoverRequest* request,
                         v1::CrossoverResponse* response) override;
  grpc::Status GetGaitMap(grpc::ServerContext* context,
                          const v1::GetGaitMapRequest* request,
                          v1::GaitMap* response) override;
  grpc::Status Transplant(grpc::ServerContext* context,
                          const v1::TransplantRequest* request,
                          v1::TransplantResponse* response) override;
  grpc::Status Evolve(
      grpc::ServerContext* context, const v1::EvolveRequest* request,
      grpc::ServerWriter<v1::EvolutionProgress>* writer) override;
  grpc::Status WatchEvolution(
      grpc::ServerContext* context, const v1::WatchEvolutionRequest* request,
      grpc::ServerWriter<v1::EvolutionProgress>* writer) override;
  grpc::Status CancelEvolution(grpc::ServerContext* context,
                               const v1::CancelEvolutionRequest* request,
                               v1::Population* response) override;
  grpc::Status GetTrace(grpc::ServerContext* context,
                        const v1::GetTraceRequest* request,
                        grpc::ServerWriter<v1::TraceChunk>* writer) override;
  grpc::Status GetServerStatus(grpc::ServerContext* context,
                               const v1::GetServerStatusRequest* request,
                               v1::ServerStatus* response) override;
  grpc::Status ListSpecies(grpc::ServerContext* context,
                           const v1::ListSpeciesRequest* request,
                           v1::ListSpeciesResponse* response) override;
  // Breeding sessions (evo_service_sessions.cc).
  grpc::Status CreateSession(grpc::ServerContext* context,
                             const v1::CreateSessionRequest* request,
                             v1::Session* response) override;
  grpc::Status InviteToSession(grpc::ServerContext* context,
                               const v1::InviteToSessionRequest* request,
                               v1::Session* response) override;
  grpc::Status JoinSession(grpc::ServerContext* context,
                           const v1::JoinSessionRequest* request,
                           v1::Session* response) override;
  grpc::Status RotateJoinCode(grpc::ServerContext* context,
                              const v1::RotateJoinCodeRequest* request,
                              v1::Session* response) override;
  grpc::Status GetSession(grpc::ServerContext* context,
                          const v1::GetSessionRequest* request,
                          v1::Session* response) override;
  grpc::Status ListBrood(grpc::ServerContext* context,
                         const v1::ListBroodRequest* request,
                         v1::ListBroodResponse* response) override;
  grpc::Status Vote(grpc::ServerContext* context,
                    const v1::VoteRequest* request,
                    v1::VoteResponse* response) override;
  grpc::Status Pick(grpc::ServerContext* context,
                    const v1::PickRequest* request,
                    v1::PickResponse* response) override;
  grpc::Status Advance(grpc::ServerContext* context,
                       const v1::AdvanceRequest* request,
                       v1::Session* response) override;
  grpc::Status ListSessions(grpc::ServerContext* context,
                            const v1::ListSessionsRequest* request,
                            v1::ListSessionsResponse* response) override;
  grpc::Status LeaveSession(grpc::ServerContext* context,
                            const v1::LeaveSessionRequest* request,
                            v1::Session* response) override;
  grpc::Status DeleteSession(grpc::ServerContext* context,
                             const v1::DeleteSessionRequest* request,
                             v1::DeleteSessionResponse* response) override;
  grpc::Status WatchSession(
      grpc::ServerContext* context, const v1::WatchSessionRequest* request,
      grpc::ServerWriter<v1::SessionEvent>* writer) override;
  grpc::Status UpdatePopulation(grpc::ServerContext* context,
                                const v1::UpdatePopulationRequest* request,
                                v1::Population* response) override;
  // The gallery (evo_service_gallery.cc).
  grpc::Status Publish(grpc::ServerContext* context,
                       const v1::PublishRequest* request,
                       v1::GalleryEntry* response) override;
  grpc::Status ListGallery(grpc::ServerContext* context,
                           const v1::ListGalleryRequest* request,
                           v1::ListGalleryResponse* response) override;
  grpc::Status GetGalleryEntry(grpc::ServerContext* context,
                               const v1::GetGalleryEntryRequest* request,
                               v1::GalleryEntry* response) override;
  grpc::Status Unpublish(grpc::ServerContext* context,
                         const v1::UnpublishRequest* request,
                         v1::UnpublishResponse* response) override;
  grpc::Status Branch(grpc::ServerContext* context,
                      const v1::BranchRequest* request,
                      v1::Population* response) override;

 private:
  absl::StatusOr<Caller> Authenticate(const grpc::ServerContext& context) {
    absl::StatusOr<Caller> caller =
        options_.require_auth && !options_.shared_token_sha256.empty()
            ? AuthenticateSharedToken(context, options_.shared_token_sha256)
            : service::Authenticate(context, store_, options_.require_auth);
    if (caller.ok() && options_.call_log != nullptr && !caller->user.empty()) {
      options_.call_log->NoteUser(&context, caller->user);
    }
    return caller;
  }
  // The re-check of an open stream's caller: its token again, then `access`
  // (the RPC's own check); while the stream blocks, watchdog_ runs it and
  // cancels the call when it fails.
  StreamRecheck Recheck(grpc::ServerContext* context,
                        StreamRecheck::AccessCheck access) {
    return StreamRecheck([this, context] { return Authenticate(*context); },
                         std::move(access), &watchdog_,
                         [context] { context->TryCancel(); });
  }
  // OK, or RESOURCE_EXHAUSTED when `adding` more evaluations would take the
  // owner's queue past the quota.
  absl::Status CheckQueue(const std::string& owner, int64_t adding);
  // EvaluateOne, admitted and run by gate_ for `caller`.
  absl::StatusOr<v1::EvaluateResponse> GatedEvaluate(
      const Caller& caller, const v1::EvaluateRequest& request);
  // BatchEvaluate's responses to `requests`, in order, the planar ones
  // evaluated together in lanes (evo_service_evaluate.cc).
  std::vector<v1::EvaluateResponse> EvaluateTogether(
      const Caller& caller, const std::vector<v1::EvaluateRequest>& requests);
  std::vector<v1::EvaluateResponse> AnswerMessages(
      const Caller& caller, std::vector<v1::EvaluateRequest>* messages,
      const std::function<bool()>& keep_going);
  // The quotas every write on a user's behalf carries into the store.
  storage::Quota WriteQuota() const;
  absl::Status FillPopulation(const storage::PopulationRecord& record,
                              v1::Population* proto);
  absl::StatusOr<v1::EvolutionProgress> Progress(int64_t population_id);
  grpc::Status StreamProgress(
      grpc::ServerContext* context, int64_t population_id,
      StreamRecheck* recheck,
      grpc::ServerWriter<v1::EvolutionProgress>* writer);
  // One WatchSession stream's position.
  struct SessionWatch {
    int64_t session_id = 0;
    int64_t population_id = 0;
    int64_t cursor = 0;         // the last event id sent
    std::string last_progress;  // serialized, to send only changes
    absl::Time last_progress_time = absl::InfinitePast();
    StreamRecheck* recheck = nullptr;  // its re-checks; writes go through it
  };
  // Sends the SNAPSHOT event; returns the id of the last stored event.
  // CANCELLED when the client went away.
  absl::StatusOr<int64_t> SendSessionSnapshot(
      const Caller& caller, const storage::SessionRecord& session,
      StreamRecheck* recheck, grpc::ServerWriter<v1::SessionEvent>* writer);
  // Sends the stored events after the cursor. false: the caller left (the
  // stream ends); ABORTED when the session was deleted; CANCELLED when the
  // client went away.
  absl::StatusOr<bool> SendSessionEvents(
      const Caller& caller, SessionWatch* watch,
      grpc::ServerWriter<v1::SessionEvent>* writer);
  // Sends a PROGRESS event if the population's progress changed and the rate
  // allows; returns how long to wait for the next change (negative: the
  // client went away).
  absl::Duration SendSessionProgress(
      SessionWatch* watch, grpc::ServerWriter<v1::SessionEvent>* writer);
  // Creates the population with its generation 0 and queues it
  // (CreatePopulation and Branch).
  absl::Status StartPopulation(
      const storage::PopulationRecord& record,
      const std::vector<storage::NewGenome>& generation0,
      v1::Population* response);
  absl::StatusOr<std::pair<storage::GalleryEntry, storage::PopulationRecord>>
  FindEntry(absl::string_view name, absl::string_view field);
  // The gallery entry or readable genome a Branch starts from.
  absl::StatusOr<std::pair<storage::GenomeRecord, storage::PopulationRecord>>
  BranchSource(const Caller& caller, absl::string_view source);
  absl::Status StoreChildren(
      const storage::GenomeRecord& first_parent,
      std::vector<storage::NewGenome> children,
      google::protobuf::RepeatedPtrField<v1::Genome>* out);

  storage::Store* const store_;
  Engine* const engine_;
  const ServiceOptions options_;
  EvaluationGate gate_;
  StreamWatchdog watchdog_;  // the blocked streams' re-checks
  const absl::Time start_time_;
  std::atomic<uint64_t> seed_counter_{0};
};

// absl::Status -> grpc::Status, keeping the code and message.
grpc::Status ToGrpc(const absl::Status& status);

// The handlers' early returns (server/base/status_macros.h's, returning the
// error as a grpc::Status through ToGrpc).
#define EVO_GRPC_RETURN_IF_ERROR(expr)                \
  do {                                                \
    const absl::Status evo_grpc_status = (expr);      \
    if (!evo_grpc_status.ok()) {                      \
      return ::evo::service::ToGrpc(evo_grpc_status); \
    }                                                 \
  } while (false)
#define EVO_GRPC_ASSIGN_OR_RETURN(lhs, expr) \
  EVO_GRPC_ASSIGN_OR_RETURN_IMPL(            \
      EVO_STATUS_CONCAT(evo_grpc_statusor_, __LINE__), lhs, expr)
#define EVO_GRPC_ASSIGN_OR_RETURN_IMPL(statusor, lhs, expr) \
  auto statusor = (expr);                                   \
  if (!statusor.ok()) {                                     \
    return ::evo::service::ToGrpc(statusor.status());       \
  }                                                         \
  lhs = *std::move(statusor)

// Every genome of one generation, by id.
absl::StatusOr<std::vector<storage::GenomeRecord>> ListGeneration(
    storage::Store* store, int64_t population_id, int64_t generation);

// A request's page_size: 0 means `default_size`, at most kMaxPageSize;
// negative is INVALID_ARGUMENT.
inline constexpr int kDefaultPageSize = 50;
inline constexpr int kMaxPageSize = 1000;
absl::StatusOr<int> PageSize(int requested,
                             int default_size = kDefaultPageSize);

// Display names and titles: at most this many bytes.
inline constexpr size_t kMaxDisplayName = 200;

// A population size: INVALID_ARGUMENT below 2, RESOURCE_EXHAUSTED above
// max_size (evod --max-population-size).
absl::Status CheckSize(int size, int max_size);

// A server-chosen seed for a request without one: unpredictable but recorded.
uint64_t FreshSeed(std::atomic<uint64_t>* counter);

}  // namespace evo::service

#endif  // EVO_SERVER_SERVICE_EVO_SERVICE_H_
