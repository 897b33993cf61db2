// FakeEvo: an in-process stand-in for evod that answers just enough of the
// API to exercise the client library and the CLI, and a server around it.
#ifndef EVO_TESTS_CLIENT_FAKE_EVO_H_
#define EVO_TESTS_CLIENT_FAKE_EVO_H_

#include <algorithm>
#include <atomic>
#include <chrono>
#include <memory>
#include <string>
#include <thread>

#include "absl/strings/str_cat.h"
#include "client/evo_client.h"
#include "evo/v1/evo.grpc.pb.h"
#include "grpcpp/security/server_credentials.h"
#include "grpcpp/server.h"
#include "grpcpp/server_builder.h"

namespace evo::client {

// Answers just enough of the API to exercise the client.
class FakeEvo final : public v1::Evo::Service {
 public:
  std::atomic<int> watch_writes{0};
  std::string last_authorization;
  // As an evod with ListSpecies and many genomes to a BatchEvaluate message
  // (EvaluateRequest.batch); otherwise as one from before them.
  std::atomic<bool> modern{false};
  std::atomic<int> batch_messages_read{0};

  grpc::Status ListSpecies(grpc::ServerContext*, const v1::ListSpeciesRequest*,
                           v1::ListSpeciesResponse* response) override {
    if (!modern.load()) {
      return grpc::Status(grpc::StatusCode::UNIMPLEMENTED, "");
    }
    response->add_species()->set_name("walker2d");
    return grpc::Status::OK;
  }

  grpc::Status Evaluate(grpc::ServerContext* context,
                        const v1::EvaluateRequest* request,
                        v1::EvaluateResponse* response) override {
    auto auth = context->client_metadata().find("authorization");
    if (auth != context->client_metadata().end()) {
      last_authorization =
          std::string(auth->second.data(), auth->second.size());
    }
    if (request->species().empty()) {
      return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, "species: empty");
    }
    double sum = 0;
    for (double g : request->genes()) sum += g;
    response->set_tag(request->tag());
    response->mutable_metrics()->set_displacement(sum);
    return grpc::Status::OK;
  }

  grpc::Status BatchEvaluate(
      grpc::ServerContext* context,
      grpc::ServerReaderWriter<v1::EvaluateResponse, v1::EvaluateRequest>*
          stream) override {
    v1::EvaluateRequest request;
    while (stream->Read(&request)) {
      ++batch_messages_read;
      v1::EvaluateResponse response;
      if (modern.load() && request.batch_size() > 0) {
        response.set_tag(request.tag());
        for (const v1::EvaluateRequest& genome : request.batch()) {
          EvaluateOneOf(context, genome, response.add_batch());
        }
      } else {
        EvaluateOneOf(context, request, &response);
      }
      if (!stream->Write(response)) break;
    }
    return grpc::Status::OK;
  }

  grpc::Status GetPopulation(grpc::ServerContext*,
                             const v1::GetPopulationRequest* request,
                             v1::Population*) override {
    return grpc::Status(grpc::StatusCode::NOT_FOUND,
                        absl::StrCat("name: no population ", request->name()));
  }

  // Ten genomes, three per page.
  grpc::Status ListGenomes(grpc::ServerContext*,
                           const v1::ListGenomesRequest* request,
                           v1::ListGenomesResponse* response) override {
    int first = 1;
    if (!request->page_token().empty())
      first = std::stoi(request->page_token());
    for (int id = first; id < first + 3 && id <= 10; ++id) {
      response->add_genomes()->set_name(GenomeName(id));
    }
    if (first + 3 <= 10)
      response->set_next_page_token(std::to_string(first + 3));
    return grpc::Status::OK;
  }

  // Off: UNIMPLEMENTED, as from an evod before it. On: the same ten genomes
  // in messages of four, the first announcing ten.
  std::atomic<bool> serve_stream_genomes{false};
  std::atomic<int> stream_genomes_calls{0};
  grpc::Status StreamGenomes(
      grpc::ServerContext*, const v1::ListGenomesRequest*,
      grpc::ServerWriter<v1::ListGenomesResponse>* writer) override {
    ++stream_genomes_calls;
    if (!serve_stream_genomes) {
      return grpc::Status(grpc::StatusCode::UNIMPLEMENTED, "not here");
    }
    for (int first = 1; first <= 10; first += 4) {
      v1::ListGenomesResponse page;
      if (first == 1) page.set_total_size(10);
      for (int id = first; id < first + 4 && id <= 10; ++id) {
        page.add_genomes()->set_name(GenomeName(id));
      }
      if (first + 4 <= 10) page.set_next_page_token(std::to_string(first + 4));
      if (!writer->Write(page)) break;
    }
    return grpc::Status::OK;
  }

  grpc::Status GetServerStatus(grpc::ServerContext*,
                               const v1::GetServerStatusRequest*,
                               v1::ServerStatus* response) override {
    response->set_version("fake");
    response->set_workers(2);
    return grpc::Status::OK;
  }

  // One progress message per generation, 1 .. generations.
  grpc::Status Evolve(
      grpc::ServerContext*, const v1::EvolveRequest* request,
      grpc::ServerWriter<v1::EvolutionProgress>* writer) override {
    for (int g = 1; g <= request->generations(); ++g) {
      v1::EvolutionProgress progress;
      progress.set_population(request->population());
      progress.set_generation(g);
      progress.set_target_generation(request->generations());
      if (!writer->Write(progress)) break;
    }
    return grpc::Status::OK;
  }

  // Never ends by itself: one message every 10 ms until cancelled.
  grpc::Status WatchEvolution(
      grpc::ServerContext* context, const v1::WatchEvolutionRequest* request,
      grpc::ServerWriter<v1::EvolutionProgress>* writer) override {
    while (!context->IsCancelled()) {
      v1::EvolutionProgress progress;
      progress.set_population(request->population());
      if (!writer->Write(progress)) break;
      ++watch_writes;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return grpc::Status::CANCELLED;
  }

  // A 2D trace of 2 nodes and 25 frames, 10 frames per chunk; genome "bad"
  // skips a chunk.
  grpc::Status GetTrace(grpc::ServerContext*,
                        const v1::GetTraceRequest* request,
                        grpc::ServerWriter<v1::TraceChunk>* writer) override {
    constexpr int kFrames = 25;
    v1::TraceChunk chunk;
    v1::TraceHeader* header = chunk.mutable_header();
    header->set_genome(request->genome());
    header->set_dims(2);
    header->set_node_count(2);
    header->add_limbs()->set_to_node(1);
    header->set_frame_rate(30);
    header->set_frame_count(kFrames);
    writer->Write(chunk);
    for (int first = 0; first < kFrames; first += 10) {
      if (request->genome() == "bad" && first == 10) continue;
      v1::TraceChunk frames;
      frames.mutable_frames()->set_first_frame(first);
      for (int f = first; f < std::min(first + 10, kFrames); ++f) {
        frames.mutable_frames()->add_times(f / 30.0);
        for (int i = 0; i < 6; ++i)
          frames.mutable_frames()->add_positions(f + i);
      }
      writer->Write(frames);
    }
    return grpc::Status::OK;
  }

 private:
  // One BatchEvaluate answer: Evaluate's, or error_code 3 without a species.
  void EvaluateOneOf(grpc::ServerContext* context,
                     const v1::EvaluateRequest& request,
                     v1::EvaluateResponse* response) {
    Evaluate(context, &request, response);
    if (request.species().empty()) {
      response->set_tag(request.tag());
      response->set_error_code(3);
    }
  }
};

// FakeEvo serving on a free loopback port.
class FakeServer {
 public:
  FakeServer() {
    grpc::ServerBuilder builder;
    builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(),
                             &port_);
    builder.RegisterService(&service_);
    server_ = builder.BuildAndStart();
  }
  ~FakeServer() {
    if (server_ != nullptr) server_->Shutdown();
  }

  bool ok() const { return server_ != nullptr && port_ > 0; }
  std::string address() const { return absl::StrCat("127.0.0.1:", port_); }
  FakeEvo& service() { return service_; }

 private:
  FakeEvo service_;
  int port_ = 0;
  std::unique_ptr<grpc::Server> server_;
};

}  // namespace evo::client

#endif  // EVO_TESTS_CLIENT_FAKE_EVO_H_
