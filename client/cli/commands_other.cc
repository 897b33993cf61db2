// evo eval | trace | status
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "client/cli/commands.h"
#include "client/cli/output.h"
#include "client/cli/path_file.h"
#include "client/svg.h"

namespace evo::cli {
namespace {

// Renders `motion` to an animated SVG at `path`; says so unless --json.
int WriteSvg(const Context& ctx, const v1::MotionTrace& motion,
             absl::string_view label, double displacement,
             const std::string& path) {
  absl::StatusOr<std::string> svg =
      client::RenderTraceSvg(motion, label, displacement);
  if (!svg.ok()) return LocalFailure(svg.status().message());
  if (absl::Status written = WriteFile(path, *svg); !written.ok()) {
    return LocalFailure(written.message());
  }
  if (!ctx.json) {
    std::printf("wrote %s: %d frames\n", path.c_str(), motion.times_size());
  }
  return kExitOk;
}

}  // namespace

void ReadPhysicsFlags(Args& args, v1::SimulationSettings* settings) {
  if (auto v = args.Int("physics", 1, 2)) {
    settings->set_physics_version(static_cast<int32_t>(*v));
  }
  if (auto v = args.Double("strength")) settings->set_muscle_strength(*v);
  if (auto v = args.Double("power")) settings->set_muscle_power(*v);
  if (auto v = args.Double("upright")) settings->set_upright_fraction(*v);
}

absl::StatusOr<std::optional<v1::FitnessPath>> ReadFitnessPathFlag(
    Context& ctx, Args& args, const std::string& species) {
  const std::optional<std::string> file = args.String("fitness-path");
  if (!file.has_value()) return std::nullopt;
  absl::StatusOr<v1::ListSpeciesResponse> known =
      ctx.client->ListSpecies({}, ctx.Call());
  if (!known.ok()) return known.status();
  for (const v1::SpeciesInfo& s : known->species()) {
    if (s.name() != species) continue;
    absl::StatusOr<v1::FitnessPath> path = ReadPathFile(*file, s.dims());
    if (!path.ok()) return path.status();
    return *std::move(path);
  }
  return absl::InvalidArgumentError(
      absl::StrCat("--species ", species,
                   " is not a species this server breeds (see evo species)"));
}

namespace {

// The EvaluateRequest of `eval`'s flags (errors in args.status()).
v1::EvaluateRequest EvalRequest(Args& args) {
  args.AtMostPositionals(0);
  args.Require("species");
  args.Require("genes");
  v1::EvaluateRequest request;
  request.set_species(args.String("species").value_or(""));
  if (auto text = args.String("genes")) {
    absl::StatusOr<std::vector<double>> genes = ParseGenes(*text);
    if (genes.ok()) {
      request.mutable_genes()->Add(genes->begin(), genes->end());
    } else {
      args.Fail(genes.status());
    }
  }
  if (auto v = args.Double("duration")) {
    request.mutable_settings()->set_duration_s(*v);
  }
  if (auto v = args.Double("frame-rate")) {
    request.mutable_settings()->set_frame_rate(*v);
  }
  ReadPhysicsFlags(args, request.mutable_settings());
  request.set_include_trace(args.Has("trace-svg"));
  return request;
}

int RunEval(Context& ctx, Args& args) {
  v1::EvaluateRequest request = EvalRequest(args);
  if (!args.status().ok()) return UsageFailure(ctx, args.status());
  absl::StatusOr<std::optional<v1::FitnessPath>> path =
      ReadFitnessPathFlag(ctx, args, request.species());
  if (absl::IsInvalidArgument(path.status())) {
    return UsageFailure(ctx, path.status());
  }
  if (!path.ok()) return RpcFailure(path.status());
  if (path->has_value()) *request.mutable_fitness_path() = **path;
  absl::StatusOr<v1::EvaluateResponse> response =
      ctx.client->Evaluate(request, ctx.Call());
  if (!response.ok()) return RpcFailure(response.status());
  if (ctx.json) {
    PrintJson(*response);
  } else {
    KeyValues kv;
    kv.Add("species", request.species());
    PrintMetrics(response->metrics(), &kv);
    kv.Print();
  }
  if (const auto path = args.String("trace-svg")) {
    return WriteSvg(ctx, response->trace(),
                    absl::StrCat(request.species(), " (not stored)"),
                    response->metrics().displacement(), *path);
  }
  return kExitOk;
}

int RunTrace(Context& ctx, Args& args) {
  v1::GetTraceRequest request;
  request.set_genome(args.Positional(0, "GENOME"));
  args.AtMostPositionals(1);
  if (auto v = args.Double("frame-rate")) request.set_frame_rate(*v);
  const std::optional<std::string> svg = args.String("svg");
  if (!args.status().ok()) return UsageFailure(ctx, args.status());
  client::TraceAssembler assembler;
  absl::Status malformed;
  absl::Status status = ctx.client->GetTrace(
      request,
      [&](const v1::TraceChunk& chunk) {
        malformed = assembler.Add(chunk);
        return malformed.ok();
      },
      ctx.Call());
  if (!status.ok()) return RpcFailure(status);
  if (!malformed.ok()) return RpcFailure(malformed);
  absl::StatusOr<client::Trace> trace = std::move(assembler).Finish();
  if (!trace.ok()) return RpcFailure(trace.status());
  if (ctx.json) {
    // One object: {"header": TraceHeader, "motion": MotionTrace}.
    std::printf("{\"header\":%s,\"motion\":%s}\n",
                ToJson(trace->header).c_str(), ToJson(trace->motion).c_str());
  } else {
    PrintTraceHeader(trace->header, trace->motion.times_size());
  }
  if (!svg.has_value()) return kExitOk;
  const std::string& genome = trace->header.genome().empty()
                                  ? request.genome()
                                  : trace->header.genome();
  return WriteSvg(ctx, trace->motion, genome,
                  trace->header.metrics().displacement(), *svg);
}

int RunStatus(Context& ctx, Args& args) {
  args.AtMostPositionals(0);
  if (!args.status().ok()) return UsageFailure(ctx, args.status());
  absl::StatusOr<v1::ServerStatus> status =
      ctx.client->GetServerStatus({}, ctx.Call());
  if (!status.ok()) return RpcFailure(status.status());
  if (ctx.json) {
    PrintJson(*status);
  } else {
    PrintServerStatus(*status);
  }
  return kExitOk;
}

int RunSpecies(Context& ctx, Args& args) {
  args.AtMostPositionals(0);
  if (!args.status().ok()) return UsageFailure(ctx, args.status());
  absl::StatusOr<v1::ListSpeciesResponse> species =
      ctx.client->ListSpecies({}, ctx.Call());
  if (!species.ok()) return RpcFailure(species.status());
  if (ctx.json) {
    PrintJson(*species);
    return kExitOk;
  }
  std::printf("%-14s %5s %4s  %s\n", "species", "genes", "dims", "description");
  for (const v1::SpeciesInfo& s : species->species()) {
    std::printf("%-14s %5d %4d  %s\n", s.name().c_str(), s.gene_count(),
                s.dims(), s.description().c_str());
  }
  return kExitOk;
}

}  // namespace

std::vector<Command> OtherCommands() {
  return {
      {"eval",
       "--species S --genes a,b,... [--duration S] [--frame-rate F] "
       "[--trace-svg FILE] [--physics 1|2] [--strength S] [--power P] "
       "[--upright F] [--fitness-path FILE]",
       "evaluate one genome server-side, storing nothing; --trace-svg: its "
       "motion as an animated SVG. --physics: the physics version (default "
       "2: finite muscles; 1: the original model). --fitness-path: also "
       "score how closely the head follows the path in FILE (path_error)",
       {{"species"},
        {"genes"},
        {"duration"},
        {"frame-rate"},
        {"trace-svg"},
        {"physics"},
        {"strength"},
        {"power"},
        {"upright"},
        {"fitness-path"}},
       RunEval},
      {"trace",
       "GENOME [--svg FILE] [--frame-rate F]",
       "replay a stored genome's motion: a summary (--json: every chunk), "
       "--svg: an animated SVG",
       {{"svg"}, {"frame-rate"}},
       RunTrace},
      {"status",
       "",
       "the server's workers, queue, throughput and database",
       {},
       RunStatus},
      {"species",
       "",
       "the species the server breeds: name, gene count, dimensions",
       {},
       RunSpecies},
  };
}

}  // namespace evo::cli
