#include "client/evo_client.h"

#include <algorithm>
#include <chrono>
#include <thread>
#include <optional>
#include <utility>

#include "absl/strings/cord.h"
#include "absl/strings/str_cat.h"
#include "client/status_conversion.h"
#include "grpcpp/create_channel.h"
#include "grpcpp/security/credentials.h"
#include "grpcpp/support/channel_arguments.h"

namespace evo::client {

// ---------------------------------------------------------------------------
// CallCanceller

void CallCanceller::Cancel() {
  std::lock_guard<std::mutex> lock(mu_);
  cancelled_ = true;
  for (grpc::ClientContext* context : contexts_) context->TryCancel();
}

bool CallCanceller::cancelled() const {
  std::lock_guard<std::mutex> lock(mu_);
  return cancelled_;
}

bool CallCanceller::Attach(grpc::ClientContext* context) {
  std::lock_guard<std::mutex> lock(mu_);
  if (cancelled_) return false;
  contexts_.push_back(context);
  return true;
}

void CallCanceller::Detach(grpc::ClientContext* context) {
  std::lock_guard<std::mutex> lock(mu_);
  contexts_.erase(std::remove(contexts_.begin(), contexts_.end(), context),
                  contexts_.end());
}

// Registers a call's context with its canceller (if any) for the call's
// lifetime.
class ScopedCall {
 public:
  ScopedCall(CallCanceller* canceller, grpc::ClientContext* context)
      : canceller_(canceller), context_(context) {
    attached_ = canceller_ == nullptr || canceller_->Attach(context_);
  }
  ~ScopedCall() {
    if (canceller_ != nullptr && attached_) canceller_->Detach(context_);
  }
  ScopedCall(const ScopedCall&) = delete;
  ScopedCall& operator=(const ScopedCall&) = delete;

  // False: the canceller had already fired; do not start the call.
  bool attached() const { return attached_; }

  // The call's final status, CANCELLED with a clear message when the
  // canceller stopped it.
  absl::Status Finish(const grpc::Status& status) const {
    if (!status.ok() && canceller_ != nullptr && canceller_->cancelled()) {
      return CancelledByClient();
    }
    return ToAbslStatus(status);
  }

  static absl::Status CancelledByClient() {
    return absl::CancelledError("call cancelled by the client");
  }

 private:
  CallCanceller* canceller_;
  grpc::ClientContext* context_;
  bool attached_ = false;
};

namespace {

// Reads a stream to its end, handing each message to on_message. Returns
// whether on_message stopped the stream (then the call is cancelled and the
// rest drained, so that Finish may be called).
template <typename Stream, typename Message>
bool ReadAll(grpc::ClientContext* context, Stream* stream,
             const std::function<bool(const Message&)>& on_message) {
  Message message;
  while (stream->Read(&message)) {
    if (!on_message(message)) {
      context->TryCancel();
      while (stream->Read(&message)) {
      }
      return true;
    }
  }
  return false;
}

// BatchEvaluate's messages (proto EvaluateRequest.batch): runs of requests
// without a trace or a batch of their own go up to kGenomesPerMessage to a
// carrier message; any other request, and a run of one, goes alone.
constexpr size_t kGenomesPerMessage = 256;

struct BatchMessage {
  size_t begin, end;  // the requests it carries: [begin, end)
  bool carrier;       // sent as one message with these requests as its batch
};

std::vector<BatchMessage> PackBatch(
    absl::Span<const v1::EvaluateRequest> requests, bool carriers) {
  std::vector<BatchMessage> messages;
  size_t i = 0;
  while (i < requests.size()) {
    const auto packable = [&](size_t k) {
      return carriers && !requests[k].include_trace() &&
             requests[k].batch_size() == 0;
    };
    size_t end = i + 1;
    if (packable(i)) {
      while (end < requests.size() && end - i < kGenomesPerMessage &&
             packable(end)) {
        ++end;
      }
    }
    messages.push_back({i, end, end - i > 1});
    i = end;
  }
  return messages;
}

bool IsUnbounded(absl::Duration timeout) {
  return timeout <= absl::ZeroDuration() || timeout == absl::InfiniteDuration();
}

}  // namespace

// ---------------------------------------------------------------------------
// Names

std::string PopulationName(int64_t id) {
  return absl::StrCat("populations/", id);
}
std::string GenomeName(int64_t id) { return absl::StrCat("genomes/", id); }

// ---------------------------------------------------------------------------
// Construction

namespace {
// The payload that marks an unreachable server; its value is the address.
constexpr absl::string_view kUnreachablePayload = "type.evo.dev/unreachable";
}  // namespace

absl::StatusOr<std::unique_ptr<EvoClient>> EvoClient::Connect(
    absl::string_view address, const ChannelOptions& options) {
  if (address.empty()) {
    return absl::InvalidArgumentError("empty server address");
  }
  std::shared_ptr<grpc::ChannelCredentials> credentials;
  if (options.use_tls) {
    grpc::SslCredentialsOptions ssl;
    ssl.pem_root_certs = options.tls_root_certificates_pem;
    credentials = grpc::SslCredentials(ssl);
  } else {
    credentials = grpc::InsecureChannelCredentials();
  }
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(options.max_receive_message_bytes);
  std::shared_ptr<grpc::Channel> channel =
      grpc::CreateCustomChannel(std::string(address), credentials, args);
  if (channel == nullptr) {
    return absl::InternalError(
        absl::StrCat("cannot create a channel to ", address));
  }
  if (options.connect_timeout > absl::ZeroDuration()) {
    const auto deadline = std::chrono::system_clock::now() +
                          absl::ToChronoMilliseconds(options.connect_timeout);
    if (!channel->WaitForConnected(deadline)) {
      absl::Status unreachable = absl::UnavailableError(
          absl::StrCat("cannot reach evod at ", address, " (no connection within ",
                       absl::FormatDuration(options.connect_timeout), ")"));
      unreachable.SetPayload(kUnreachablePayload,
                             absl::Cord(std::string(address)));
      return unreachable;
    }
  }
  auto client = std::make_unique<EvoClient>(std::move(channel), options);
  client->address_ = std::string(address);
  return client;
}

bool IsUnreachable(const absl::Status& status) {
  return absl::IsUnavailable(status) &&
         status.GetPayload(kUnreachablePayload).has_value();
}

std::string UnreachableAddress(const absl::Status& status) {
  const auto address = status.GetPayload(kUnreachablePayload);
  return address.has_value() ? std::string(*address) : std::string();
}

absl::Status EvoClient::Classify(absl::Status status) const {
  // A server's own UNAVAILABLE ("shutting down") comes over a ready channel.
  if (!absl::IsUnavailable(status) || address_.empty() ||
      channel_->GetState(false) == GRPC_CHANNEL_READY) {
    return status;
  }
  absl::Status unreachable = absl::UnavailableError(absl::StrCat(
      "cannot reach evod at ", address_, " (", status.message(), ")"));
  unreachable.SetPayload(kUnreachablePayload, absl::Cord(address_));
  return unreachable;
}

EvoClient::EvoClient(std::shared_ptr<grpc::Channel> channel,
                     ChannelOptions options)
    : options_(std::move(options)),
      channel_(std::move(channel)),
      stub_(v1::Evo::NewStub(channel_)) {}

void EvoClient::Prepare(grpc::ClientContext* context,
                        const CallOptions& options) const {
  const absl::Duration timeout =
      options.timeout.value_or(options_.default_timeout);
  if (!IsUnbounded(timeout)) {
    context->set_deadline(std::chrono::system_clock::now() +
                          absl::ToChronoMicroseconds(timeout));
  }
  if (!options_.bearer_token.empty()) {
    context->AddMetadata("authorization",
                         absl::StrCat("Bearer ", options_.bearer_token));
  }
  context->set_wait_for_ready(options.wait_for_ready);
}

// ---------------------------------------------------------------------------
// Generic unary and server-streaming calls

template <typename Request, typename Response>
absl::StatusOr<Response> EvoClient::Unary(
    grpc::Status (v1::Evo::Stub::*method)(grpc::ClientContext*, const Request&,
                                          Response*),
    const Request& request, const CallOptions& options) {
  grpc::ClientContext context;
  Prepare(&context, options);
  ScopedCall call(options.canceller, &context);
  if (!call.attached()) return ScopedCall::CancelledByClient();
  Response response;
  absl::Status status = Classify(
      call.Finish((stub_.get()->*method)(&context, request, &response)));
  if (!status.ok()) return status;
  return response;
}

template <typename Request, typename Response>
absl::Status EvoClient::ServerStream(
    std::unique_ptr<grpc::ClientReader<Response>> (v1::Evo::Stub::*method)(
        grpc::ClientContext*, const Request&),
    const Request& request, const Callback<Response>& on_message,
    const CallOptions& options) {
  grpc::ClientContext context;
  Prepare(&context, options);
  ScopedCall call(options.canceller, &context);
  if (!call.attached()) return ScopedCall::CancelledByClient();
  std::unique_ptr<grpc::ClientReader<Response>> reader =
      (stub_.get()->*method)(&context, request);
  const bool stopped = ReadAll(&context, reader.get(), on_message);
  const grpc::Status status = reader->Finish();
  if (stopped) return absl::OkStatus();
  return Classify(call.Finish(status));
}

// ---------------------------------------------------------------------------
// Evaluation

absl::StatusOr<v1::EvaluateResponse> EvoClient::Evaluate(
    const v1::EvaluateRequest& request, const CallOptions& options) {
  return Unary(&v1::Evo::Stub::Evaluate, request, options);
}

absl::Status EvoClient::BatchEvaluate(
    absl::Span<const v1::EvaluateRequest> requests,
    const Callback<v1::EvaluateResponse>& on_response,
    const CallOptions& options) {
  const std::vector<BatchMessage> messages =
      PackBatch(requests, TakesCarriers(options));
  grpc::ClientContext context;
  Prepare(&context, options);
  ScopedCall call(options.canceller, &context);
  if (!call.attached()) return ScopedCall::CancelledByClient();
  auto stream = stub_->BatchEvaluate(&context);
  // The sync API needs a writer thread: writing everything before reading can
  // deadlock on flow control once the server's responses fill the window.
  std::thread writer([&stream, &messages, requests] {
    for (const BatchMessage& m : messages) {
      bool written;
      if (m.carrier) {
        v1::EvaluateRequest carrier;
        for (size_t i = m.begin; i < m.end; ++i) {
          *carrier.add_batch() = requests[i];
        }
        written = stream->Write(carrier);
      } else {
        written = stream->Write(requests[m.begin]);
      }
      if (!written) break;  // the call failed or was cancelled
    }
    stream->WritesDone();
  });
  // One response per message, in order; a carrier's holds its genomes' in
  // its batch, or (a carrier evod refused) one error for all of them.
  size_t next = 0;
  v1::EvaluateResponse response;
  bool stopped = false;
  while (!stopped && stream->Read(&response)) {
    if (next >= messages.size()) break;  // more answers than messages
    const BatchMessage& m = messages[next++];
    if (!m.carrier) {
      stopped = !on_response(response);
      continue;
    }
    const size_t count = m.end - m.begin;
    if (static_cast<size_t>(response.batch_size()) == count) {
      for (const v1::EvaluateResponse& one : response.batch()) {
        if (!on_response(one)) {
          stopped = true;
          break;
        }
      }
      continue;
    }
    for (size_t i = m.begin; i < m.end && !stopped; ++i) {
      v1::EvaluateResponse error;
      error.set_tag(requests[i].tag());
      error.set_error_code(response.error_code() != 0 ? response.error_code()
                                                      : 13);  // INTERNAL
      error.set_error_message(response.error_message());
      stopped = !on_response(error);
    }
  }
  if (stopped) {
    context.TryCancel();
    while (stream->Read(&response)) {
    }
  }
  writer.join();
  const grpc::Status status = stream->Finish();
  if (stopped) return absl::OkStatus();
  return Classify(call.Finish(status));
}

bool EvoClient::TakesCarriers(const CallOptions& options) {
  const int known = takes_carriers_.load(std::memory_order_relaxed);
  if (known != 0) return known > 0;
  CallOptions probe = options;
  probe.canceller = nullptr;  // a probe of its own, not the caller's call
  const absl::StatusOr<v1::ListSpeciesResponse> species =
      ListSpecies({}, probe);
  if (species.ok()) {
    takes_carriers_.store(1, std::memory_order_relaxed);
    return true;
  }
  if (species.status().code() == absl::StatusCode::kUnimplemented) {
    takes_carriers_.store(-1, std::memory_order_relaxed);
  }
  return false;
}

absl::StatusOr<std::vector<v1::EvaluateResponse>> EvoClient::BatchEvaluateAll(
    absl::Span<const v1::EvaluateRequest> requests,
    const CallOptions& options) {
  std::vector<v1::EvaluateResponse> responses;
  responses.reserve(requests.size());
  absl::Status status = BatchEvaluate(
      requests,
      [&responses](const v1::EvaluateResponse& response) {
        responses.push_back(response);
        return true;
      },
      options);
  if (!status.ok()) return status;
  return responses;
}

// ---------------------------------------------------------------------------
// Populations

absl::StatusOr<v1::Population> EvoClient::CreatePopulation(
    const v1::CreatePopulationRequest& request, const CallOptions& options) {
  return Unary(&v1::Evo::Stub::CreatePopulation, request, options);
}

absl::StatusOr<v1::Population> EvoClient::GetPopulation(
    const v1::GetPopulationRequest& request, const CallOptions& options) {
  return Unary(&v1::Evo::Stub::GetPopulation, request, options);
}

absl::StatusOr<v1::GaitMap> EvoClient::GetGaitMap(
    const v1::GetGaitMapRequest& request, const CallOptions& options) {
  return Unary(&v1::Evo::Stub::GetGaitMap, request, options);
}

absl::StatusOr<v1::ListPopulationsResponse> EvoClient::ListPopulations(
    const v1::ListPopulationsRequest& request, const CallOptions& options) {
  return Unary(&v1::Evo::Stub::ListPopulations, request, options);
}

absl::StatusOr<std::vector<v1::Population>> EvoClient::ListAllPopulations(
    v1::ListPopulationsRequest request, const CallOptions& options) {
  std::vector<v1::Population> populations;
  do {
    absl::StatusOr<v1::ListPopulationsResponse> page =
        ListPopulations(request, options);
    if (!page.ok()) return page.status();
    for (v1::Population& population : *page->mutable_populations()) {
      populations.push_back(std::move(population));
    }
    request.set_page_token(page->next_page_token());
  } while (!request.page_token().empty());
  return populations;
}

absl::StatusOr<v1::DeletePopulationResponse> EvoClient::DeletePopulation(
    const v1::DeletePopulationRequest& request, const CallOptions& options) {
  return Unary(&v1::Evo::Stub::DeletePopulation, request, options);
}

absl::StatusOr<v1::ListGenerationStatsResponse> EvoClient::ListGenerationStats(
    const v1::ListGenerationStatsRequest& request, const CallOptions& options) {
  return Unary(&v1::Evo::Stub::ListGenerationStats, request, options);
}

absl::StatusOr<std::vector<v1::GenerationStats>>
EvoClient::ListAllGenerationStats(v1::ListGenerationStatsRequest request,
                                  const CallOptions& options) {
  std::vector<v1::GenerationStats> generations;
  for (;;) {
    absl::StatusOr<v1::ListGenerationStatsResponse> page =
        ListGenerationStats(request, options);
    if (!page.ok()) return page.status();
    generations.insert(generations.end(), page->generations().begin(),
                       page->generations().end());
    if (page->next_start_generation() == 0) return generations;
    request.set_start_generation(page->next_start_generation());
  }
}

// ---------------------------------------------------------------------------
// Genomes

absl::StatusOr<v1::SubmitGenomesResponse> EvoClient::SubmitGenomes(
    const v1::SubmitGenomesRequest& request, const CallOptions& options) {
  return Unary(&v1::Evo::Stub::SubmitGenomes, request, options);
}

absl::StatusOr<v1::Genome> EvoClient::GetGenome(
    const v1::GetGenomeRequest& request, const CallOptions& options) {
  return Unary(&v1::Evo::Stub::GetGenome, request, options);
}

absl::StatusOr<v1::ListGenomesResponse> EvoClient::ListGenomes(
    const v1::ListGenomesRequest& request, const CallOptions& options) {
  return Unary(&v1::Evo::Stub::ListGenomes, request, options);
}

// A listing's announced count is trusted this far (a larger one is still
// listed, the vector growing as it goes).
constexpr int64_t kMaxReservedGenomes = 10'000'000;

absl::Status EvoClient::StreamGenomes(
    const v1::ListGenomesRequest& request,
    const Callback<v1::ListGenomesResponse>& on_page,
    const CallOptions& options) {
  return ServerStream(&v1::Evo::Stub::StreamGenomes, request, on_page, options);
}

absl::StatusOr<std::vector<v1::Genome>> EvoClient::ListAllGenomes(
    v1::ListGenomesRequest request, const CallOptions& options) {
  std::vector<v1::Genome> genomes;
  bool unimplemented = false;
  {
    grpc::ClientContext context;
    Prepare(&context, options);
    ScopedCall call(options.canceller, &context);
    if (!call.attached()) return ScopedCall::CancelledByClient();
    std::unique_ptr<grpc::ClientReader<v1::ListGenomesResponse>> reader =
        stub_->StreamGenomes(&context, request);
    // One page object, reused: its emptied messages take the next page's.
    v1::ListGenomesResponse page;
    while (reader->Read(&page)) {
      // Sized once from the first message's count: growing the vector page
      // by page would touch twice the memory, and fresh memory is much of a
      // large listing's cost.
      if (page.has_total_size() && page.total_size() > 0 &&
          page.total_size() <= kMaxReservedGenomes) {
        genomes.reserve(static_cast<size_t>(page.total_size()));
      }
      for (v1::Genome& genome : *page.mutable_genomes()) {
        genomes.push_back(std::move(genome));
      }
    }
    const grpc::Status status = reader->Finish();
    // An evod from before StreamGenomes: page by page instead.
    unimplemented = status.error_code() == grpc::StatusCode::UNIMPLEMENTED &&
                    genomes.empty();
    absl::Status finished = Classify(call.Finish(status));
    if (!finished.ok() && !unimplemented) return finished;
  }
  if (unimplemented) return ListAllGenomesByPage(std::move(request), options);
  return genomes;
}

absl::StatusOr<std::vector<v1::Genome>> EvoClient::ListAllGenomesByPage(
    v1::ListGenomesRequest request, const CallOptions& options) {
  std::vector<v1::Genome> genomes;
  do {
    absl::StatusOr<v1::ListGenomesResponse> page =
        ListGenomes(request, options);
    if (!page.ok()) return page.status();
    for (v1::Genome& genome : *page->mutable_genomes()) {
      genomes.push_back(std::move(genome));
    }
    request.set_page_token(page->next_page_token());
  } while (!request.page_token().empty());
  return genomes;
}

absl::StatusOr<v1::GetLineageResponse> EvoClient::GetLineage(
    const v1::GetLineageRequest& request, const CallOptions& options) {
  return Unary(&v1::Evo::Stub::GetLineage, request, options);
}

absl::StatusOr<v1::MutateResponse> EvoClient::Mutate(
    const v1::MutateRequest& request, const CallOptions& options) {
  return Unary(&v1::Evo::Stub::Mutate, request, options);
}

absl::StatusOr<v1::CrossoverResponse> EvoClient::Crossover(
    const v1::CrossoverRequest& request, const CallOptions& options) {
  return Unary(&v1::Evo::Stub::Crossover, request, options);
}

absl::StatusOr<v1::TransplantResponse> EvoClient::Transplant(
    const v1::TransplantRequest& request, const CallOptions& options) {
  return Unary(&v1::Evo::Stub::Transplant, request, options);
}

// ---------------------------------------------------------------------------
// Evolution

absl::Status EvoClient::Evolve(
    const v1::EvolveRequest& request,
    const Callback<v1::EvolutionProgress>& on_progress,
    const CallOptions& options) {
  return ServerStream(&v1::Evo::Stub::Evolve, request, on_progress, options);
}

absl::Status EvoClient::WatchEvolution(
    const v1::WatchEvolutionRequest& request,
    const Callback<v1::EvolutionProgress>& on_progress,
    const CallOptions& options) {
  return ServerStream(&v1::Evo::Stub::WatchEvolution, request, on_progress,
                      options);
}

absl::StatusOr<v1::Session> EvoClient::CreateSession(
    const v1::CreateSessionRequest& request, const CallOptions& options) {
  return Unary(&v1::Evo::Stub::CreateSession, request, options);
}

absl::StatusOr<v1::Session> EvoClient::InviteToSession(
    const v1::InviteToSessionRequest& request, const CallOptions& options) {
  return Unary(&v1::Evo::Stub::InviteToSession, request, options);
}

absl::StatusOr<v1::Session> EvoClient::JoinSession(
    const v1::JoinSessionRequest& request, const CallOptions& options) {
  return Unary(&v1::Evo::Stub::JoinSession, request, options);
}

absl::StatusOr<v1::Session> EvoClient::RotateJoinCode(
    const v1::RotateJoinCodeRequest& request, const CallOptions& options) {
  return Unary(&v1::Evo::Stub::RotateJoinCode, request, options);
}

absl::StatusOr<v1::Session> EvoClient::GetSession(
    const v1::GetSessionRequest& request, const CallOptions& options) {
  return Unary(&v1::Evo::Stub::GetSession, request, options);
}

absl::StatusOr<v1::ListBroodResponse> EvoClient::ListBrood(
    const v1::ListBroodRequest& request, const CallOptions& options) {
  return Unary(&v1::Evo::Stub::ListBrood, request, options);
}

absl::StatusOr<v1::VoteResponse> EvoClient::Vote(const v1::VoteRequest& request,
                                                 const CallOptions& options) {
  return Unary(&v1::Evo::Stub::Vote, request, options);
}

absl::StatusOr<v1::PickResponse> EvoClient::Pick(const v1::PickRequest& request,
                                                 const CallOptions& options) {
  return Unary(&v1::Evo::Stub::Pick, request, options);
}

absl::StatusOr<v1::Session> EvoClient::Advance(
    const v1::AdvanceRequest& request, const CallOptions& options) {
  return Unary(&v1::Evo::Stub::Advance, request, options);
}

absl::StatusOr<v1::ListSessionsResponse> EvoClient::ListSessions(
    const v1::ListSessionsRequest& request, const CallOptions& options) {
  return Unary(&v1::Evo::Stub::ListSessions, request, options);
}

absl::StatusOr<v1::Session> EvoClient::LeaveSession(
    const v1::LeaveSessionRequest& request, const CallOptions& options) {
  return Unary(&v1::Evo::Stub::LeaveSession, request, options);
}

absl::StatusOr<v1::DeleteSessionResponse> EvoClient::DeleteSession(
    const v1::DeleteSessionRequest& request, const CallOptions& options) {
  return Unary(&v1::Evo::Stub::DeleteSession, request, options);
}

absl::Status EvoClient::WatchSession(const v1::WatchSessionRequest& request,
                                     const Callback<v1::SessionEvent>& on_event,
                                     const CallOptions& options) {
  return ServerStream(&v1::Evo::Stub::WatchSession, request, on_event, options);
}

absl::StatusOr<v1::Population> EvoClient::UpdatePopulation(
    const v1::UpdatePopulationRequest& request, const CallOptions& options) {
  return Unary(&v1::Evo::Stub::UpdatePopulation, request, options);
}

absl::StatusOr<v1::GalleryEntry> EvoClient::Publish(
    const v1::PublishRequest& request, const CallOptions& options) {
  return Unary(&v1::Evo::Stub::Publish, request, options);
}

absl::StatusOr<v1::ListGalleryResponse> EvoClient::ListGallery(
    const v1::ListGalleryRequest& request, const CallOptions& options) {
  return Unary(&v1::Evo::Stub::ListGallery, request, options);
}

absl::StatusOr<v1::GalleryEntry> EvoClient::GetGalleryEntry(
    const v1::GetGalleryEntryRequest& request, const CallOptions& options) {
  return Unary(&v1::Evo::Stub::GetGalleryEntry, request, options);
}

absl::StatusOr<v1::UnpublishResponse> EvoClient::Unpublish(
    const v1::UnpublishRequest& request, const CallOptions& options) {
  return Unary(&v1::Evo::Stub::Unpublish, request, options);
}

absl::StatusOr<v1::Population> EvoClient::Branch(
    const v1::BranchRequest& request, const CallOptions& options) {
  return Unary(&v1::Evo::Stub::Branch, request, options);
}

absl::StatusOr<v1::Population> EvoClient::CancelEvolution(
    const v1::CancelEvolutionRequest& request, const CallOptions& options) {
  return Unary(&v1::Evo::Stub::CancelEvolution, request, options);
}

// ---------------------------------------------------------------------------
// Traces

absl::Status EvoClient::GetTrace(const v1::GetTraceRequest& request,
                                 const Callback<v1::TraceChunk>& on_chunk,
                                 const CallOptions& options) {
  return ServerStream(&v1::Evo::Stub::GetTrace, request, on_chunk, options);
}

namespace {

absl::Status Malformed(absl::string_view what) {
  return absl::InternalError(absl::StrCat("malformed trace stream: ", what));
}

}  // namespace

absl::Status TraceAssembler::Add(const v1::TraceChunk& chunk) {
  v1::MotionTrace& motion = trace_.motion;
  if (chunk.has_header()) {
    if (have_header_) return Malformed("a second header");
    have_header_ = true;
    trace_.header = chunk.header();
    motion.set_dims(chunk.header().dims());
    motion.set_node_count(chunk.header().node_count());
    *motion.mutable_limbs() = chunk.header().limbs();
    motion.set_frame_rate(chunk.header().frame_rate());
    return absl::OkStatus();
  }
  if (!chunk.has_frames()) return Malformed("an empty chunk");
  if (!have_header_) return Malformed("frames before the header");
  const v1::TraceFrames& frames = chunk.frames();
  if (frames.first_frame() != motion.times_size()) {
    return Malformed(absl::StrCat("frames from ", frames.first_frame(),
                                  " after ", motion.times_size()));
  }
  const int64_t per_frame =
      static_cast<int64_t>(motion.node_count() + 1) * motion.dims();
  if (static_cast<int64_t>(frames.positions_size()) !=
      per_frame * frames.times_size()) {
    return Malformed(absl::StrCat("a chunk of ", frames.times_size(),
                                  " frames with ", frames.positions_size(),
                                  " coordinates"));
  }
  motion.mutable_times()->Add(frames.times().begin(), frames.times().end());
  motion.mutable_positions()->Add(frames.positions().begin(),
                                  frames.positions().end());
  return absl::OkStatus();
}

absl::StatusOr<Trace> TraceAssembler::Finish() && {
  if (!have_header_) return Malformed("no header");
  if (trace_.motion.times_size() != trace_.header.frame_count()) {
    return Malformed(absl::StrCat(trace_.motion.times_size(), " frames of ",
                                  trace_.header.frame_count()));
  }
  return std::move(trace_);
}

absl::StatusOr<Trace> EvoClient::FetchTrace(const v1::GetTraceRequest& request,
                                            const CallOptions& options) {
  TraceAssembler assembler;
  absl::Status malformed;
  absl::Status status = GetTrace(
      request,
      [&](const v1::TraceChunk& chunk) {
        malformed = assembler.Add(chunk);
        return malformed.ok();
      },
      options);
  if (!status.ok()) return status;
  if (!malformed.ok()) return malformed;
  return std::move(assembler).Finish();
}

// ---------------------------------------------------------------------------
// Server

absl::StatusOr<v1::ServerStatus> EvoClient::GetServerStatus(
    const v1::GetServerStatusRequest& request, const CallOptions& options) {
  return Unary(&v1::Evo::Stub::GetServerStatus, request, options);
}

absl::StatusOr<v1::ListSpeciesResponse> EvoClient::ListSpecies(
    const v1::ListSpeciesRequest& request, const CallOptions& options) {
  return Unary(&v1::Evo::Stub::ListSpecies, request, options);
}

}  // namespace evo::client
