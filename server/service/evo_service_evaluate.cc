// EvoService's direct evaluations: Evaluate and BatchEvaluate, admitted and
// run by the evaluation gate (evaluation_gate.h) on the handler's thread and
// threads of their own, never queued behind population work.
#include <algorithm>
#include <functional>
#include <iterator>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "server/service/convert.h"
#include "server/service/evaluator.h"
#include "server/service/evo_service.h"
#include "server/service/stream_read_ahead.h"
#include "server/sim/evaluate.h"
#include "server/sim/model.h"
#include "server/sim/species.h"

namespace evo::service {
namespace {

// Up to 10 s of motion at 120 steps/s, the defaults: a few milliseconds.
constexpr int64_t kQuickSteps = 1200;
// BatchEvaluate: genomes read ahead of the evaluation, and the most taken
// together (lanes of sim::EvaluateBatch, split across the threads), counted
// by genome whether they come one to a message or many (a batch).
constexpr size_t kReadAhead = 512;
constexpr size_t kMostTogether = 256;
// The most genomes one BatchEvaluate message may carry (EvaluateRequest.batch).
constexpr int kMostInOneMessage = 1000;
// The most quick evaluations one slice runs inline, on the handler's thread.
constexpr size_t kMostInline = 16;

absl::Status CheckSpecies(const std::string& species, const char* field) {
  absl::StatusOr<const sim::Species*> found = sim::FindSpecies(species);
  if (found.ok()) return absl::OkStatus();
  return absl::InvalidArgumentError(
      absl::StrCat(field, ": ", found.status().message()));
}

// The request's fitness path compiled for its species, or null without one.
// Precondition: the species is known.
absl::StatusOr<std::shared_ptr<const sim::CompiledPath>> RequestPath(
    const v1::EvaluateRequest& request) {
  if (!request.has_fitness_path()) return nullptr;
  return CompilePathFor(PathFromProto(request.fitness_path()),
                        request.species(), "fitness_path");
}

// Evaluates one EvaluateRequest (validation included).
absl::StatusOr<v1::EvaluateResponse> EvaluateOne(
    const v1::EvaluateRequest& request) {
  absl::Status species = CheckSpecies(request.species(), "species");
  if (!species.ok()) return species;
  absl::StatusOr<sim::Settings> settings =
      SettingsFromProto(request.settings());
  if (!settings.ok()) return settings.status();
  absl::StatusOr<sim::Phenotype> phenotype =
      sim::Express(request.species(), GenesFromProto(request.genes()));
  if (!phenotype.ok()) return phenotype.status();
  absl::StatusOr<sim::Model> model = sim::Compile(*phenotype, *settings);
  if (!model.ok()) return model.status();
  absl::StatusOr<std::shared_ptr<const sim::CompiledPath>> path =
      RequestPath(request);
  if (!path.ok()) return path.status();
  model->target_path = *std::move(path);
  absl::StatusOr<sim::Evaluation> e =
      sim::Evaluate(*model, YieldingEvaluationOptions(request.include_trace()));
  if (!e.ok()) return e.status();
  v1::EvaluateResponse response;
  response.set_tag(request.tag());
  MetricsToProto(*e, response.mutable_metrics());
  if (e->trace.has_value()) TraceToProto(*e->trace, response.mutable_trace());
  return response;
}

// The trace bytes an Evaluate will make (0 without include_trace), or the
// request's own validation error.
absl::StatusOr<int64_t> EstimatedTraceBytes(
    const v1::EvaluateRequest& request) {
  if (!request.include_trace()) return 0;
  absl::Status species = CheckSpecies(request.species(), "species");
  if (!species.ok()) return species;
  absl::StatusOr<sim::Settings> settings =
      SettingsFromProto(request.settings());
  if (!settings.ok()) return settings.status();
  absl::StatusOr<sim::Phenotype> phenotype =
      sim::Express(request.species(), GenesFromProto(request.genes()));
  if (!phenotype.ok()) return int64_t{0};  // EvaluateOne reports it
  const double rate = std::min(settings->frame_rate,
                               static_cast<double>(settings->steps_per_second));
  const auto frames = static_cast<int64_t>(settings->duration_s * rate) + 2;
  return TraceBytes(frames, phenotype->body.node_count(), phenotype->body.dims);
}

v1::EvaluateResponse ErrorResponse(const v1::EvaluateRequest& request,
                                   const absl::Status& status) {
  v1::EvaluateResponse response;
  response.set_tag(request.tag());
  response.set_error_code(static_cast<int>(status.code()));
  response.set_error_message(std::string(status.message()));
  return response;
}

// The model a request would be evaluated with, when it can run in lanes
// beside others: without a trace, and valid (planar and spatial figures both
// have lanes). Anything else goes through EvaluateOne alone, which gives it
// its own result or error.
std::optional<sim::Model> LaneModel(const v1::EvaluateRequest& request) {
  if (request.include_trace()) return std::nullopt;
  if (!CheckSpecies(request.species(), "species").ok()) return std::nullopt;
  absl::StatusOr<sim::Settings> settings =
      SettingsFromProto(request.settings());
  if (!settings.ok()) return std::nullopt;
  absl::StatusOr<sim::Phenotype> phenotype =
      sim::Express(request.species(), GenesFromProto(request.genes()));
  if (!phenotype.ok()) return std::nullopt;
  absl::StatusOr<sim::Model> model = sim::Compile(*phenotype, *settings);
  if (!model.ok()) return std::nullopt;
  absl::StatusOr<std::shared_ptr<const sim::CompiledPath>> path =
      RequestPath(request);
  if (!path.ok()) return std::nullopt;
  model->target_path = *std::move(path);
  return *std::move(model);
}

// The genomes a BatchEvaluate message carries: itself, or its batch.
size_t GenomesIn(const v1::EvaluateRequest& message) {
  return message.batch_size() == 0 ? 1
                                   : static_cast<size_t>(message.batch_size());
}

// Whether a message with a batch is a well-formed carrier (the proto's
// EvaluateRequest.batch): nothing of its own but its tag, at most
// kMostInOneMessage genomes, none with a batch or a trace.
absl::Status CheckCarrier(const v1::EvaluateRequest& message) {
  if (!message.species().empty() || message.genes_size() > 0 ||
      message.has_settings() || message.include_trace() ||
      message.has_fitness_path()) {
    return absl::InvalidArgumentError(
        "batch: a message with a batch carries no genome of its own (leave "
        "species, genes, settings, include_trace and fitness_path unset)");
  }
  if (message.batch_size() > kMostInOneMessage) {
    return absl::InvalidArgumentError(
        absl::StrCat("batch: ", message.batch_size(),
                     " genomes in one message; at most ", kMostInOneMessage));
  }
  for (int i = 0; i < message.batch_size(); ++i) {
    const v1::EvaluateRequest& genome = message.batch(i);
    if (genome.batch_size() > 0) {
      return absl::InvalidArgumentError(
          absl::StrCat("batch[", i, "].batch: a batch cannot hold batches"));
    }
    if (genome.include_trace()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "batch[", i,
          "].include_trace: a trace goes in a message of its own"));
    }
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<v1::EvaluateResponse> EvoService::GatedEvaluate(
    const Caller& caller, const v1::EvaluateRequest& request) {
  absl::StatusOr<int64_t> bytes = EstimatedTraceBytes(request);
  if (!bytes.ok()) return bytes.status();
  absl::StatusOr<EvaluationGate::Ticket> ticket =
      gate_.Admit(caller.user, *bytes);
  if (!ticket.ok()) return ticket.status();
  absl::StatusOr<v1::EvaluateResponse> result =
      absl::InternalError("not evaluated");
  absl::StatusOr<sim::Settings> settings =
      SettingsFromProto(request.settings());
  const bool quick = settings.ok() && settings->step_count() <= kQuickSteps;
  gate_.Run(*ticket, quick, [&] { result = EvaluateOne(request); });
  return result;
}

grpc::Status EvoService::Evaluate(grpc::ServerContext* context,
                                  const v1::EvaluateRequest* request,
                                  v1::EvaluateResponse* response) {
  EVO_AUTHENTICATE(caller, context);
  EVO_GRPC_ASSIGN_OR_RETURN(v1::EvaluateResponse result,
                            GatedEvaluate(caller, *request));
  *response = std::move(result);
  return grpc::Status::OK;
}

// Requests that can share lanes (LaneModel) are evaluated together, split
// into slices of at least 4 (a pack of AVX2 lanes) run at once, one per
// thread, up to options_.evaluation_threads. Each slice counts as one of the
// user's running evaluations (a thread, as a lone Evaluate is): the first is
// admitted as Evaluate would be (so it may be refused, and runs inline when
// quick), each further one only where the user is below its limit
// (EvaluationGate::AdmitSpare), in the bulk class. The rest are evaluated one
// at a time. Lanes give each genome exactly a lone evaluation's result
// (sim::EvaluateBatch), so every response is the one GatedEvaluate would give.
std::vector<v1::EvaluateResponse> EvoService::EvaluateTogether(
    const Caller& caller, const std::vector<v1::EvaluateRequest>& requests) {
  std::vector<v1::EvaluateResponse> responses(requests.size());
  std::vector<sim::Model> models;
  std::vector<size_t> slots;  // models[j] answers requests[slots[j]]
  bool quick = true;
  for (size_t i = 0; i < requests.size(); ++i) {
    std::optional<sim::Model> model = LaneModel(requests[i]);
    if (!model.has_value()) {
      absl::StatusOr<v1::EvaluateResponse> alone =
          GatedEvaluate(caller, requests[i]);
      responses[i] = alone.ok() ? *std::move(alone)
                                : ErrorResponse(requests[i], alone.status());
      continue;
    }
    quick = quick && model->step_count <= kQuickSteps;
    models.push_back(*std::move(model));
    slots.push_back(i);
  }
  if (models.empty()) return responses;
  absl::StatusOr<EvaluationGate::Ticket> first = gate_.Admit(caller.user, 0);
  if (!first.ok()) {
    for (size_t slot : slots) {
      responses[slot] = ErrorResponse(requests[slot], first.status());
    }
    return responses;
  }
  std::vector<EvaluationGate::Ticket> tickets;
  tickets.push_back(*std::move(first));
  const size_t most_threads = std::min<size_t>(
      static_cast<size_t>(std::max(1, options_.evaluation_threads)),
      (models.size() + 3) / 4);
  while (tickets.size() < most_threads) {
    std::optional<EvaluationGate::Ticket> spare = gate_.AdmitSpare(caller.user);
    if (!spare.has_value()) break;
    tickets.push_back(*std::move(spare));
  }
  const size_t threads = tickets.size();
  std::vector<absl::StatusOr<sim::Evaluation>> results(models.size());
  const auto run_slice = [&](size_t slice) {
    const size_t begin = models.size() * slice / threads;
    const size_t end = models.size() * (slice + 1) / threads;
    std::vector<const sim::Model*> pointers;
    for (size_t j = begin; j < end; ++j) pointers.push_back(&models[j]);
    // Quick (inline on the handler's thread) only if the slice is: a few
    // quick evaluations in lanes.
    gate_.Run(tickets[slice], quick && end - begin <= kMostInline, [&] {
      std::vector<absl::StatusOr<sim::Evaluation>> slice_results =
          sim::EvaluateBatch(pointers, YieldingEvaluationOptions());
      for (size_t j = begin; j < end; ++j) {
        results[j] = std::move(slice_results[j - begin]);
      }
    });
  };
  std::vector<std::thread> others;
  for (size_t slice = 1; slice < threads; ++slice) {
    others.emplace_back(run_slice, slice);
  }
  run_slice(0);
  for (std::thread& t : others) t.join();
  for (size_t j = 0; j < models.size(); ++j) {
    const v1::EvaluateRequest& request = requests[slots[j]];
    if (!results[j].ok()) {
      responses[slots[j]] = ErrorResponse(request, results[j].status());
      continue;
    }
    v1::EvaluateResponse& response = responses[slots[j]];
    response.set_tag(request.tag());
    MetricsToProto(*results[j], response.mutable_metrics());
  }
  return responses;
}

// The answers to BatchEvaluate messages, one per message in order: every
// genome they carry, alone or in batches, is evaluated together
// (EvaluateTogether, kMostTogether at a time), and a batch's answers go back
// in one message. Empty when `keep_going`, asked between those parts, says
// to stop.
std::vector<v1::EvaluateResponse> EvoService::AnswerMessages(
    const Caller& caller, std::vector<v1::EvaluateRequest>* messages,
    const std::function<bool()>& keep_going) {
  std::vector<v1::EvaluateRequest> genomes;
  // Per message: how many of `genomes` it carried, or -1 for a bad carrier.
  std::vector<int> carried;
  std::vector<v1::EvaluateResponse> answers(messages->size());
  for (size_t m = 0; m < messages->size(); ++m) {
    v1::EvaluateRequest& message = (*messages)[m];
    if (message.batch_size() == 0) {
      carried.push_back(0);
      genomes.push_back(std::move(message));
      continue;
    }
    const absl::Status bad = CheckCarrier(message);
    if (!bad.ok()) {
      carried.push_back(-1);
      answers[m] = ErrorResponse(message, bad);
      continue;
    }
    carried.push_back(message.batch_size());
    answers[m].set_tag(message.tag());
    for (v1::EvaluateRequest& genome : *message.mutable_batch()) {
      genomes.push_back(std::move(genome));
    }
  }
  // At most kMostTogether at a time, so that a carrier of many long
  // evaluations still lets the stream notice a loss between them.
  std::vector<v1::EvaluateResponse> responses;
  responses.reserve(genomes.size());
  for (size_t begin = 0; begin < genomes.size(); begin += kMostTogether) {
    if (begin > 0 && !keep_going()) return {};
    const size_t end = std::min(genomes.size(), begin + kMostTogether);
    const std::vector<v1::EvaluateRequest> part(
        std::make_move_iterator(genomes.begin() +
                                static_cast<ptrdiff_t>(begin)),
        std::make_move_iterator(genomes.begin() + static_cast<ptrdiff_t>(end)));
    for (v1::EvaluateResponse& r : EvaluateTogether(caller, part)) {
      responses.push_back(std::move(r));
    }
  }
  size_t next = 0;
  for (size_t m = 0; m < messages->size(); ++m) {
    if (carried[m] == 0) {
      answers[m] = std::move(responses[next++]);
      continue;
    }
    for (int i = 0; i < carried[m]; ++i) {
      *answers[m].add_batch() = std::move(responses[next++]);
    }
  }
  return answers;
}

// Answers every request, in order. The requests that have arrived by the time
// the last ones are answered are evaluated together (EvaluateTogether); a
// client that sends one and waits for its answer gets each evaluated alone, as
// before. A bad request gets its error in its own response and the stream goes
// on.
grpc::Status EvoService::BatchEvaluate(
    grpc::ServerContext* context,
    grpc::ServerReaderWriter<v1::EvaluateResponse, v1::EvaluateRequest>*
        stream) {
  EVO_AUTHENTICATE(caller, context);
  // A revoked token ends the stream at its next request (or within a second
  // while a response waits for a client that does not read).
  StreamRecheck recheck = Recheck(
      context, [](const Caller& /*again*/) { return absl::OkStatus(); });
  using Stream =
      grpc::ServerReaderWriter<v1::EvaluateResponse, v1::EvaluateRequest>;
  StreamReadAhead<v1::EvaluateRequest, Stream> reader(
      stream, &recheck, kReadAhead, [context] { context->TryCancel(); },
      &GenomesIn);
  std::vector<v1::EvaluateRequest> messages;
  while (!context->IsCancelled() &&
         reader.Take(kMostTogether, &messages, options_.batch_linger)) {
    // Requests read before a loss are not answered after it either.
    const absl::Status due = recheck.Due();
    if (!due.ok()) {
      reader.Stop();
      return ToGrpc(due);
    }
    const std::vector<v1::EvaluateResponse> answers = AnswerMessages(
        caller, &messages,
        [&] { return !context->IsCancelled() && recheck.Due().ok(); });
    if (answers.size() != messages.size()) {  // stopped between parts
      reader.Stop();
      const absl::Status lost = recheck.Due();
      return lost.ok() ? grpc::Status::CANCELLED : ToGrpc(lost);
    }
    for (const v1::EvaluateResponse& response : answers) {
      if (!recheck.Write(stream, response)) {
        reader.Stop();
        return grpc::Status::CANCELLED;
      }
    }
  }
  reader.Stop();
  if (context->IsCancelled()) return grpc::Status::CANCELLED;
  return ToGrpc(reader.status());
}

}  // namespace evo::service
