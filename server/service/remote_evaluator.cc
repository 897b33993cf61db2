#include "server/service/remote_evaluator.h"

#include <cmath>
#include <cstdio>
#include <utility>

#include "absl/strings/str_cat.h"
#include "server/service/convert.h"

namespace evo::service {
namespace {

constexpr absl::Duration kLogEvery = absl::Seconds(10);
// An evaluator that does not answer a ping within this long is taken out of
// rotation; one is sent after this long without one.
constexpr int kKeepaliveMs = 2000;

// round_robin over the resolved addresses, each checked with
// grpc.health.v1.Health/Watch for the server's overall status ("").
constexpr char kServiceConfig[] =
    R"({"loadBalancingConfig": [{"round_robin": {}}],)"
    R"( "healthCheckConfig": {"serviceName": ""}})";

std::shared_ptr<grpc::ChannelCredentials> ChannelCredentials(
    const RemoteEvaluatorOptions& options) {
  if (options.root_certificates.empty()) {
    return grpc::InsecureChannelCredentials();
  }
  grpc::SslCredentialsOptions ssl;
  ssl.pem_root_certs = options.root_certificates;
  return grpc::SslCredentials(ssl);
}

// Whether an answer could be an evaluation of `request`: finite metrics of
// exactly its steps. Anything else (a broken or mismatched evaluator) is not
// taken.
// With a path, the error must be positive: an evaluator from before
// fitness paths ignores the field and answers 0, and no real motion follows
// a path to the last bit at every step.
bool Plausible(const sim::Evaluation& e, const EvaluationRequest& request) {
  const bool path_ok = request.target_path == nullptr
                           ? e.path_error == 0.0
                           : e.path_error > 0.0 && std::isfinite(e.path_error);
  return e.steps == request.settings.step_count() &&
         std::isfinite(e.displacement) && std::isfinite(e.distance) &&
         std::isfinite(e.head_height) &&
         std::isfinite(e.upright_displacement) &&
         std::isfinite(e.motor_clock) && path_ok;
}

}  // namespace

// One EvaluateBatch call: its requests, their answers, and which are still
// unanswered (the next attempt's requests).
struct RemoteEvaluator::Batch {
  const std::vector<EvaluationRequest>* requests;
  std::vector<v1::EvaluateRequest> protos;  // tag = index
  std::vector<absl::StatusOr<sim::Evaluation>> results;
  std::vector<bool> answered;
  std::vector<size_t> pending;
  int64_t answered_count = 0;
};

absl::StatusOr<std::unique_ptr<RemoteEvaluator>> RemoteEvaluator::Create(
    RemoteEvaluatorOptions options) {
  if (options.target.empty()) {
    return absl::InvalidArgumentError(
        "--evaluators is empty; it must be a gRPC target such as "
        "ipv4:127.0.0.1:50052,127.0.0.1:50053 or dns:///evaluators:50052");
  }
  return std::unique_ptr<RemoteEvaluator>(
      new RemoteEvaluator(std::move(options)));
}

RemoteEvaluator::RemoteEvaluator(RemoteEvaluatorOptions options)
    : options_(std::move(options)) {
  grpc::ChannelArguments args;
  args.SetServiceConfigJSON(kServiceConfig);
  // An evaluator that restarts is back in rotation within a fraction of a
  // second, not after gRPC's default 1 s to 120 s reconnection backoff.
  args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 100);
  args.SetInt(GRPC_ARG_MIN_RECONNECT_BACKOFF_MS, 100);
  args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 2000);
  // A hung evaluator (its host frozen, the process stopped) keeps its TCP
  // connection and its health stream open, so neither shows it; an HTTP/2
  // ping it does not answer does. The connection is then dropped, cannot be
  // remade, and round_robin leaves the evaluator out until it answers again.
  // (Evaluators accept pings this often: StartGrpcServer.)
  args.SetInt(GRPC_ARG_KEEPALIVE_TIME_MS, kKeepaliveMs);
  args.SetInt(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, kKeepaliveMs);
  args.SetInt(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
  args.SetInt(GRPC_ARG_HTTP2_MAX_PINGS_WITHOUT_DATA, 0);
  channel_ = grpc::CreateCustomChannel(options_.target,
                                       ChannelCredentials(options_), args);
  stub_ = v1::Evo::NewStub(channel_);
}

bool RemoteEvaluator::WaitForEvaluator(absl::Duration timeout) {
  return channel_->WaitForConnected(absl::ToChronoTime(absl::Now() + timeout));
}

RemoteEvaluatorStats RemoteEvaluator::Stats() const {
  absl::MutexLock lock(&mu_);
  return stats_;
}

std::optional<FleetStatus> RemoteEvaluator::Fleet() const {
  FleetStatus fleet;
  fleet.ready =
      channel_->GetState(/*try_to_connect=*/false) == GRPC_CHANNEL_READY;
  absl::MutexLock lock(&mu_);
  fleet.batches = stats_.batches;
  fleet.retries = stats_.retries;
  for (const auto& [code, count] : stats_.failures) {
    fleet.failed_attempts += count;
  }
  return fleet;
}

void RemoteEvaluator::Cancel() {
  absl::MutexLock lock(&mu_);
  cancelled_ = true;
  for (grpc::ClientContext* context : in_flight_) context->TryCancel();
}

bool RemoteEvaluator::PauseUnlessCancelled(absl::Duration pause) {
  absl::MutexLock lock(&mu_);
  const absl::Time until = absl::Now() + pause;
  auto cancelled = [this]()
                       ABSL_SHARED_LOCKS_REQUIRED(mu_) { return cancelled_; };
  mu_.AwaitWithDeadline(absl::Condition(&cancelled), until);
  return !cancelled_;
}

void RemoteEvaluator::NoteAttempt(const grpc::Status& status) {
  absl::MutexLock lock(&mu_);
  if (status.ok()) return;
  ++stats_.failures[status.error_code()];
  if (cancelled_) return;
  // One line at the first failure, then at most one every kLogEvery with the
  // count since: a lost fleet is a line every few seconds, not a flood.
  ++unlogged_failures_;
  const absl::Time now = absl::Now();
  if (now - last_log_ < kLogEvery) return;
  std::fprintf(stderr,
               "evod: evaluators %s: %lld batch attempt%s failed, the last "
               "with %s: %s; retrying until they are answered\n",
               options_.target.c_str(),
               static_cast<long long>(unlogged_failures_),
               unlogged_failures_ == 1 ? "" : "s",
               absl::StatusCodeToString(
                   static_cast<absl::StatusCode>(status.error_code()))
                   .c_str(),
               status.error_message().c_str());
  unlogged_failures_ = 0;
  last_log_ = now;
}

std::vector<absl::StatusOr<sim::Evaluation>> RemoteEvaluator::EvaluateBatch(
    const std::vector<EvaluationRequest>& requests) {
  Batch batch;
  batch.requests = &requests;
  batch.results.assign(requests.size(),
                       absl::UnavailableError(
                           "not evaluated: the evaluator fleet was cancelled"));
  batch.answered.assign(requests.size(), false);
  for (size_t i = 0; i < requests.size(); ++i) {
    v1::EvaluateRequest& proto = batch.protos.emplace_back();
    proto.set_species(requests[i].species);
    proto.mutable_genes()->Add(requests[i].genes.begin(),
                               requests[i].genes.end());
    SettingsToProto(requests[i].settings, proto.mutable_settings());
    if (requests[i].target_path != nullptr) {
      PathToProto(requests[i].target_path->source(),
                  proto.mutable_fitness_path());
    }
    proto.set_tag(i);
    batch.pending.push_back(i);
  }
  absl::Duration backoff = options_.first_backoff;
  for (int attempt = 0; !batch.pending.empty(); ++attempt) {
    if (attempt >= 2) {
      if (!PauseUnlessCancelled(backoff)) break;
      backoff = std::min(backoff * 2, options_.max_backoff);
    }
    if (attempt >= 1) {
      absl::MutexLock lock(&mu_);
      if (cancelled_) break;
      ++stats_.retries;
    }
    NoteAttempt(Attempt(&batch));
  }
  absl::MutexLock lock(&mu_);
  if (batch.pending.empty()) ++stats_.batches;  // not one cut short by Cancel
  stats_.evaluations += batch.answered_count;
  return std::move(batch.results);
}

grpc::Status RemoteEvaluator::Attempt(Batch* batch) {
  const std::vector<EvaluationRequest>& requests = *batch->requests;
  int64_t steps = 0;
  for (size_t i : batch->pending) steps += requests[i].settings.step_count();
  grpc::ClientContext context;
  // Wait for a ready evaluator (up to the deadline) rather than fail at once
  // while none is.
  context.set_wait_for_ready(true);
  context.set_deadline(absl::ToChronoTime(absl::Now() + options_.base_deadline +
                                          options_.deadline_per_step *
                                              static_cast<double>(steps)));
  if (!options_.token.empty()) {
    context.AddMetadata("authorization",
                        absl::StrCat("Bearer ", options_.token));
  }
  {
    absl::MutexLock lock(&mu_);
    if (cancelled_) return grpc::Status::CANCELLED;
    in_flight_.insert(&context);
  }
  std::unique_ptr<
      grpc::ClientReaderWriter<v1::EvaluateRequest, v1::EvaluateResponse>>
      stream = stub_->BatchEvaluate(&context);
  // The batch leaves in as few frames as fit, half-closed with the last
  // request, so the evaluator has it whole at once (its batch_linger).
  for (size_t k = 0; k < batch->pending.size(); ++k) {
    const v1::EvaluateRequest& request = batch->protos[batch->pending[k]];
    if (k + 1 < batch->pending.size()) {
      if (!stream->Write(request, grpc::WriteOptions().set_buffer_hint())) {
        break;
      }
    } else {
      stream->WriteLast(request, grpc::WriteOptions());
    }
  }
  // The first per-request error not taken as an outcome, for the status.
  grpc::Status refused;
  v1::EvaluateResponse response;
  while (stream->Read(&response)) {
    const uint64_t tag = response.tag();
    if (tag >= requests.size() || batch->answered[tag]) continue;
    if (response.error_code() == 0) {
      sim::Evaluation e = MetricsFromProto(response.metrics());
      if (!Plausible(e, requests[tag])) {
        refused =
            grpc::Status(grpc::StatusCode::INTERNAL,
                         absl::StrCat("an evaluator answered request ", tag,
                                      " with implausible metrics (", e.steps,
                                      " steps; a mismatched build?)"));
        continue;
      }
      batch->results[tag] = std::move(e);
    } else if (response.error_code() ==
               static_cast<int>(grpc::StatusCode::INTERNAL)) {
      // The simulation diverged: the genome's outcome, as with local workers.
      batch->results[tag] = absl::InternalError(response.error_message());
    } else {
      if (refused.ok()) {
        refused =
            grpc::Status(static_cast<grpc::StatusCode>(response.error_code()),
                         response.error_message());
      }
      continue;
    }
    batch->answered[tag] = true;
    ++batch->answered_count;
  }
  grpc::Status status = stream->Finish();
  {
    absl::MutexLock lock(&mu_);
    in_flight_.erase(&context);
  }
  std::vector<size_t> left;
  for (size_t i : batch->pending) {
    if (!batch->answered[i]) left.push_back(i);
  }
  batch->pending = std::move(left);
  if (status.ok() && !batch->pending.empty()) {
    status = refused.ok() ? grpc::Status(grpc::StatusCode::DATA_LOSS,
                                         absl::StrCat("an evaluator left ",
                                                      batch->pending.size(),
                                                      " requests unanswered"))
                          : refused;
  }
  return status;
}

}  // namespace evo::service
