// EvoClient: a thin C++ client of the evo.v1.Evo gRPC service
// (proto/evo/v1/evo.proto is the API reference).
//
// One method per RPC. Unary RPCs return absl::StatusOr<response>; streaming
// RPCs take a callback that is called once per message, in order, on the
// calling thread, and return the stream's final status. A callback that returns
// false stops the stream: the call is cancelled client-side and the method
// returns OK. A gRPC error keeps its code and message
// (client/status_conversion.h).
//
//   absl::StatusOr<std::unique_ptr<evo::client::EvoClient>> client =
//       evo::client::EvoClient::Connect("127.0.0.1:50051");
//   if (!client.ok()) return client.status();
//   evo::v1::CreatePopulationRequest request;
//   request.set_species("walker2d");
//   request.set_size(20);
//   absl::StatusOr<evo::v1::Population> population =
//       (*client)->CreatePopulation(request);
//   ...
//   evo::v1::EvolveRequest evolve;
//   evolve.set_population(population->name());
//   evolve.set_generations(5);
//   absl::Status done = (*client)->Evolve(
//       evolve, [](const evo::v1::EvolutionProgress& progress) {
//         std::printf("generation %lld\n", (long long)progress.generation());
//         return true;  // keep streaming
//       });
//
// An EvoClient is thread-safe: any number of threads may make calls at once.
// Deadlines: every call takes CallOptions; without a timeout there, the
// client's ChannelOptions::default_timeout applies (none by default). For a
// stream the deadline covers the whole stream.
#ifndef EVO_CLIENT_EVO_CLIENT_H_
#define EVO_CLIENT_EVO_CLIENT_H_

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/time/time.h"
#include "absl/types/span.h"
#include "evo/v1/evo.grpc.pb.h"
#include "evo/v1/evo.pb.h"
#include "grpcpp/channel.h"
#include "grpcpp/client_context.h"

namespace evo::client {

// How to reach the server. Only what is set here differs between channels;
// everything per call is in CallOptions.
struct ChannelOptions {
  // Transport security. false (the default): plaintext. true: TLS (evod
  // --tls-cert/--tls-key) trusting tls_root_certificates_pem (empty: the
  // system's roots).
  bool use_tls = false;
  std::string tls_root_certificates_pem;
  // When set, every call carries the metadata "authorization: Bearer <token>":
  // an API token from `evod user add`, which evod requires unless it runs with
  // --insecure-no-auth.
  std::string bearer_token;
  // Largest response accepted. Evaluate with include_trace can be large (a
  // 120 s, 1000 frames/s 3D trace is about 40 MB); the gRPC default is 4 MB.
  int max_receive_message_bytes = 256 << 20;
  // The deadline of a call whose CallOptions set none. Zero or infinite: none.
  absl::Duration default_timeout = absl::ZeroDuration();
  // Connect() only: when positive, wait up to this long for the channel to be
  // ready and fail with UNAVAILABLE if it is not. Zero: connect lazily (the
  // first call connects; a server that is down fails that call with
  // UNAVAILABLE).
  absl::Duration connect_timeout = absl::ZeroDuration();
};

// Cancels calls from another thread: the CLI's SIGINT thread, a test's
// watchdog. Cancel() cancels every call in flight that was made with this
// canceller and makes later ones fail at once; such calls return CANCELLED.
// Thread-safe. Not async-signal-safe: call it from a thread, not a handler.
class CallCanceller {
 public:
  CallCanceller() = default;
  CallCanceller(const CallCanceller&) = delete;
  CallCanceller& operator=(const CallCanceller&) = delete;

  void Cancel();
  bool cancelled() const;

 private:
  friend class ScopedCall;
  // False when already cancelled (the call must not start).
  bool Attach(grpc::ClientContext* context);
  void Detach(grpc::ClientContext* context);

  mutable std::mutex mu_;
  bool cancelled_ = false;
  std::vector<grpc::ClientContext*> contexts_;
};

struct CallOptions {
  // The call's deadline, counted from its start; for a stream, the whole
  // stream. Unset: ChannelOptions::default_timeout. Zero or
  // absl::InfiniteDuration(): no deadline.
  std::optional<absl::Duration> timeout;
  // When the server is unreachable, wait for it (until the deadline) instead
  // of failing at once with UNAVAILABLE. Handy right after starting a server.
  bool wait_for_ready = false;
  // Not owned; may be null. See CallCanceller.
  CallCanceller* canceller = nullptr;
};

// A whole motion trace from GetTrace: the header, and the frames gathered into
// one MotionTrace (dims, node_count, limbs and frame_rate from the header).
struct Trace {
  v1::TraceHeader header;
  v1::MotionTrace motion;
};

// Gathers GetTrace's chunks into a Trace, checking the stream as it goes:
// the header first and once, then frames contiguous from frame 0, each with
// (node_count + 1) * dims coordinates, frame_count of them in all. Errors are
// INTERNAL ("malformed trace stream: ..."). FetchTrace uses it; use it
// directly to also look at each chunk (as `evo trace --json` does).
class TraceAssembler {
 public:
  absl::Status Add(const v1::TraceChunk& chunk);
  // The trace, once the stream has ended; an error if it is incomplete.
  absl::StatusOr<Trace> Finish() &&;

 private:
  bool have_header_ = false;
  Trace trace_;
};

// Whether a call failed because the server could not be reached at all (no
// connection: nothing listening, an unknown host, a refused TLS handshake),
// as opposed to an answer of the server. Such a status is UNAVAILABLE with
// the message "cannot reach evod at ADDRESS (gRPC's detail)"; its address is
// UnreachableAddress(status).
bool IsUnreachable(const absl::Status& status);
std::string UnreachableAddress(const absl::Status& status);

// "populations/{id}" and "genomes/{id}".
std::string PopulationName(int64_t id);
std::string GenomeName(int64_t id);

class EvoClient {
 public:
  template <typename Message>
  using Callback = std::function<bool(const Message&)>;

  // A client of the server at `address` ("host:port", e.g. "127.0.0.1:50051";
  // any gRPC target such as "dns:///host:port" or "unix:/path" works too).
  // Fails with INVALID_ARGUMENT on an empty address and UNAVAILABLE when
  // options.connect_timeout is positive and the server is not reachable in
  // that time.
  static absl::StatusOr<std::unique_ptr<EvoClient>> Connect(
      absl::string_view address, const ChannelOptions& options = {});

  // A client on an existing channel (e.g. grpc::Server::InProcessChannel in
  // tests). options.connect_timeout and the transport fields are not used.
  explicit EvoClient(std::shared_ptr<grpc::Channel> channel,
                     ChannelOptions options = {});

  EvoClient(const EvoClient&) = delete;
  EvoClient& operator=(const EvoClient&) = delete;

  std::shared_ptr<grpc::Channel> channel() const { return channel_; }

  // --- Evaluation
  absl::StatusOr<v1::EvaluateResponse> Evaluate(
      const v1::EvaluateRequest& request, const CallOptions& options = {});
  // Sends every request (from a writer thread) while reading the responses,
  // which come in request order, one per request; a bad genome gets
  // error_code set in its own response and the stream goes on. Runs of
  // requests without a trace go up to 256 to a message
  // (EvaluateRequest.batch), which costs gRPC a small part of 256 messages'
  // work on both sides; to an evod older than that, one a message.
  absl::Status BatchEvaluate(absl::Span<const v1::EvaluateRequest> requests,
                             const Callback<v1::EvaluateResponse>& on_response,
                             const CallOptions& options = {});
  // BatchEvaluate, collecting the responses.
  absl::StatusOr<std::vector<v1::EvaluateResponse>> BatchEvaluateAll(
      absl::Span<const v1::EvaluateRequest> requests,
      const CallOptions& options = {});

  // --- Populations
  absl::StatusOr<v1::Population> CreatePopulation(
      const v1::CreatePopulationRequest& request,
      const CallOptions& options = {});
  absl::StatusOr<v1::Population> GetPopulation(
      const v1::GetPopulationRequest& request, const CallOptions& options = {});
  absl::StatusOr<v1::GaitMap> GetGaitMap(const v1::GetGaitMapRequest& request,
                                         const CallOptions& options = {});
  absl::StatusOr<v1::ListPopulationsResponse> ListPopulations(
      const v1::ListPopulationsRequest& request,
      const CallOptions& options = {});
  // Every page of ListPopulations from request.page_token on (each page is a
  // call with its own deadline).
  absl::StatusOr<std::vector<v1::Population>> ListAllPopulations(
      v1::ListPopulationsRequest request, const CallOptions& options = {});
  absl::StatusOr<v1::DeletePopulationResponse> DeletePopulation(
      const v1::DeletePopulationRequest& request,
      const CallOptions& options = {});
  // One page of per-generation statistics, from request.start_generation on.
  absl::StatusOr<v1::ListGenerationStatsResponse> ListGenerationStats(
      const v1::ListGenerationStatsRequest& request,
      const CallOptions& options = {});
  // Every generation's statistics from request.start_generation to the
  // newest, following next_start_generation (each page is a call with its
  // own deadline).
  absl::StatusOr<std::vector<v1::GenerationStats>> ListAllGenerationStats(
      v1::ListGenerationStatsRequest request, const CallOptions& options = {});

  // --- Genomes
  absl::StatusOr<v1::SubmitGenomesResponse> SubmitGenomes(
      const v1::SubmitGenomesRequest& request, const CallOptions& options = {});
  absl::StatusOr<v1::Genome> GetGenome(const v1::GetGenomeRequest& request,
                                       const CallOptions& options = {});
  absl::StatusOr<v1::ListGenomesResponse> ListGenomes(
      const v1::ListGenomesRequest& request, const CallOptions& options = {});
  // The listing's pages in one server stream (StreamGenomes), from
  // request.page_token on: on_page gets each (return false to stop). The
  // options' timeout bounds the whole stream.
  absl::Status StreamGenomes(const v1::ListGenomesRequest& request,
                             const Callback<v1::ListGenomesResponse>& on_page,
                             const CallOptions& options = {});
  // Every genome of the listing from request.page_token on, through
  // StreamGenomes (so only those that exist when it starts); from an evod
  // without it, ListAllGenomesByPage. The options' timeout bounds the whole
  // stream.
  absl::StatusOr<std::vector<v1::Genome>> ListAllGenomes(
      v1::ListGenomesRequest request, const CallOptions& options = {});
  // Every page of ListGenomes from request.page_token on, a call per page
  // (each with the options' timeout); genomes added meanwhile may be
  // included.
  absl::StatusOr<std::vector<v1::Genome>> ListAllGenomesByPage(
      v1::ListGenomesRequest request, const CallOptions& options = {});
  absl::StatusOr<v1::GetLineageResponse> GetLineage(
      const v1::GetLineageRequest& request, const CallOptions& options = {});
  absl::StatusOr<v1::MutateResponse> Mutate(const v1::MutateRequest& request,
                                            const CallOptions& options = {});
  absl::StatusOr<v1::CrossoverResponse> Crossover(
      const v1::CrossoverRequest& request, const CallOptions& options = {});
  absl::StatusOr<v1::TransplantResponse> Transplant(
      const v1::TransplantRequest& request, const CallOptions& options = {});

  // --- Evolution
  // Streams progress until the target is reached (or, with request.detach, the
  // one message the server sends). Stopping the stream (the callback returns
  // false, or a CallCanceller) does not stop the run: it belongs to the server.
  absl::Status Evolve(const v1::EvolveRequest& request,
                      const Callback<v1::EvolutionProgress>& on_progress,
                      const CallOptions& options = {});
  absl::Status WatchEvolution(
      const v1::WatchEvolutionRequest& request,
      const Callback<v1::EvolutionProgress>& on_progress,
      const CallOptions& options = {});
  absl::StatusOr<v1::Population> CancelEvolution(
      const v1::CancelEvolutionRequest& request,
      const CallOptions& options = {});

  // --- Traces
  // The raw chunks: first the header, then frames in order.
  absl::Status GetTrace(const v1::GetTraceRequest& request,
                        const Callback<v1::TraceChunk>& on_chunk,
                        const CallOptions& options = {});
  // The whole trace, checked for consistency (header first, frames contiguous,
  // frame_count frames of the right size); a malformed stream is INTERNAL.
  absl::StatusOr<Trace> FetchTrace(const v1::GetTraceRequest& request,
                                   const CallOptions& options = {});

  // --- Breeding sessions
  absl::StatusOr<v1::Session> CreateSession(
      const v1::CreateSessionRequest& request, const CallOptions& options = {});
  absl::StatusOr<v1::Session> InviteToSession(
      const v1::InviteToSessionRequest& request,
      const CallOptions& options = {});
  absl::StatusOr<v1::Session> JoinSession(const v1::JoinSessionRequest& request,
                                          const CallOptions& options = {});
  absl::StatusOr<v1::Session> RotateJoinCode(
      const v1::RotateJoinCodeRequest& request,
      const CallOptions& options = {});
  absl::StatusOr<v1::Session> GetSession(const v1::GetSessionRequest& request,
                                         const CallOptions& options = {});
  absl::StatusOr<v1::ListBroodResponse> ListBrood(
      const v1::ListBroodRequest& request, const CallOptions& options = {});
  absl::StatusOr<v1::VoteResponse> Vote(const v1::VoteRequest& request,
                                        const CallOptions& options = {});
  absl::StatusOr<v1::PickResponse> Pick(const v1::PickRequest& request,
                                        const CallOptions& options = {});
  absl::StatusOr<v1::Session> Advance(const v1::AdvanceRequest& request,
                                      const CallOptions& options = {});
  absl::StatusOr<v1::ListSessionsResponse> ListSessions(
      const v1::ListSessionsRequest& request, const CallOptions& options = {});
  absl::StatusOr<v1::Session> LeaveSession(
      const v1::LeaveSessionRequest& request, const CallOptions& options = {});
  absl::StatusOr<v1::DeleteSessionResponse> DeleteSession(
      const v1::DeleteSessionRequest& request, const CallOptions& options = {});
  // Streams the session's events (a SNAPSHOT first) until the callback
  // returns false, the call is cancelled, or the server ends the stream.
  absl::Status WatchSession(const v1::WatchSessionRequest& request,
                            const Callback<v1::SessionEvent>& on_event,
                            const CallOptions& options = {});
  absl::StatusOr<v1::Population> UpdatePopulation(
      const v1::UpdatePopulationRequest& request,
      const CallOptions& options = {});

  // --- The gallery
  absl::StatusOr<v1::GalleryEntry> Publish(const v1::PublishRequest& request,
                                           const CallOptions& options = {});
  absl::StatusOr<v1::ListGalleryResponse> ListGallery(
      const v1::ListGalleryRequest& request, const CallOptions& options = {});
  absl::StatusOr<v1::GalleryEntry> GetGalleryEntry(
      const v1::GetGalleryEntryRequest& request,
      const CallOptions& options = {});
  absl::StatusOr<v1::UnpublishResponse> Unpublish(
      const v1::UnpublishRequest& request, const CallOptions& options = {});
  absl::StatusOr<v1::Population> Branch(const v1::BranchRequest& request,
                                        const CallOptions& options = {});

  // --- Server
  absl::StatusOr<v1::ServerStatus> GetServerStatus(
      const v1::GetServerStatusRequest& request = {},
      const CallOptions& options = {});
  absl::StatusOr<v1::ListSpeciesResponse> ListSpecies(
      const v1::ListSpeciesRequest& request = {},
      const CallOptions& options = {});

 private:
  template <typename Request, typename Response>
  absl::StatusOr<Response> Unary(
      grpc::Status (v1::Evo::Stub::*method)(grpc::ClientContext*,
                                            const Request&, Response*),
      const Request& request, const CallOptions& options);
  template <typename Request, typename Response>
  absl::Status ServerStream(std::unique_ptr<grpc::ClientReader<Response>> (
                                v1::Evo::Stub::*method)(grpc::ClientContext*,
                                                        const Request&),
                            const Request& request,
                            const Callback<Response>& on_message,
                            const CallOptions& options);
  // Sets the deadline, metadata and wait-for-ready of a new call.
  void Prepare(grpc::ClientContext* context, const CallOptions& options) const;
  // `status`, or the IsUnreachable form of it when it is UNAVAILABLE and the
  // channel has no connection.
  absl::Status Classify(absl::Status status) const;

  // Whether the server takes many genomes to a BatchEvaluate message
  // (EvaluateRequest.batch): asked once, by whether it has ListSpecies,
  // which came in the same release; an older evod (UNIMPLEMENTED) gets one
  // genome a message. Any other failure is not remembered.
  bool TakesCarriers(const CallOptions& options);

  std::string address_;  // the target given to Connect ("" for a channel)
  ChannelOptions options_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::Evo::Stub> stub_;
  // TakesCarriers' answer: 0 not asked yet, 1 yes, -1 no.
  std::atomic<int> takes_carriers_{0};
};

}  // namespace evo::client

#endif  // EVO_CLIENT_EVO_CLIENT_H_
