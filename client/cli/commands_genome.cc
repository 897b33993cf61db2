// evo genome submit | show | list | lineage, evo mutate, evo cross
#include <cstdint>
#include <cstdio>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "client/cli/commands.h"
#include "client/cli/output.h"

namespace evo::cli {
namespace {

constexpr int64_t kInt32Max = std::numeric_limits<int32_t>::max();
constexpr int64_t kInt64Max = std::numeric_limits<int64_t>::max();

constexpr std::pair<absl::string_view, int> kStates[] = {
    {"pending", v1::PENDING},
    {"running", v1::RUNNING},
    {"done", v1::DONE},
    {"failed", v1::FAILED}};

// Prints genomes (submitted, children): JSON of the whole response, or a table.
int PrintGenomes(
    const Context& ctx, const google::protobuf::Message& response,
    const google::protobuf::RepeatedPtrField<v1::Genome>& genomes) {
  if (ctx.json) {
    PrintJson(response);
  } else {
    PrintGenomeTable(genomes);
  }
  return kExitOk;
}

int RunSubmit(Context& ctx, Args& args) {
  v1::SubmitGenomesRequest request;
  request.set_population(args.Positional(0, "POP"));
  args.AtMostPositionals(1);
  args.Require("genes");
  for (const std::string& text : args.Strings("genes")) {
    absl::StatusOr<std::vector<double>> genes = ParseGenes(text);
    if (!genes.ok()) {
      args.Fail(genes.status());
      break;
    }
    request.add_genomes()->mutable_genes()->Add(genes->begin(), genes->end());
  }
  if (!args.status().ok()) return UsageFailure(ctx, args.status());
  absl::StatusOr<v1::SubmitGenomesResponse> response =
      ctx.client->SubmitGenomes(request, ctx.Call());
  if (!response.ok()) return RpcFailure(response.status());
  return PrintGenomes(ctx, *response, response->genomes());
}

int RunShow(Context& ctx, Args& args) {
  v1::GetGenomeRequest request;
  request.set_name(args.Positional(0, "GENOME"));
  args.AtMostPositionals(1);
  if (!args.status().ok()) return UsageFailure(ctx, args.status());
  absl::StatusOr<v1::Genome> genome =
      ctx.client->GetGenome(request, ctx.Call());
  if (!genome.ok()) return RpcFailure(genome.status());
  if (ctx.json) {
    PrintJson(*genome);
  } else {
    PrintGenome(*genome);
  }
  return kExitOk;
}

// The ListGenomesRequest of `genome list`'s flags (errors in args.status()).
v1::ListGenomesRequest ListRequest(Args& args) {
  v1::ListGenomesRequest request;
  request.set_population(args.Positional(0, "POP"));
  args.AtMostPositionals(1);
  if (auto v = args.Int("generation", 0, kInt64Max)) request.set_generation(*v);
  if (auto v = args.Int("top", 1, kInt32Max)) {
    request.set_order(v1::BY_FITNESS);
    request.set_page_size(static_cast<int32_t>(*v));
  }
  if (auto v = args.String("after")) request.set_after(*v);
  if (auto v = args.Choice("state", kStates)) {
    request.set_state(static_cast<v1::EvaluationState>(*v));
  }
  if (args.Has("top") && args.Has("all")) {
    args.Fail(absl::InvalidArgumentError("--top and --all do not mix"));
  }
  return request;
}

int RunList(Context& ctx, Args& args) {
  v1::ListGenomesRequest request = ListRequest(args);
  if (!args.status().ok()) return UsageFailure(ctx, args.status());
  std::vector<v1::Genome> genomes;
  std::string more;
  if (args.Has("all")) {
    // One stream of pages (StreamGenomes; page by page from an older evod),
    // not a round trip per 50 genomes.
    absl::StatusOr<std::vector<v1::Genome>> listed =
        ctx.client->ListAllGenomes(request, ctx.Call());
    if (!listed.ok()) return RpcFailure(listed.status());
    genomes = std::move(*listed);
  } else {
    absl::StatusOr<v1::ListGenomesResponse> page =
        ctx.client->ListGenomes(request, ctx.Call());
    if (!page.ok()) return RpcFailure(page.status());
    genomes.assign(page->genomes().begin(), page->genomes().end());
    more = page->next_page_token();
  }
  if (ctx.json) {
    for (const v1::Genome& genome : genomes) PrintJson(genome);
    return kExitOk;
  }
  if (genomes.empty()) {
    std::printf("no genomes\n");
    return kExitOk;
  }
  PrintGenomeTable(genomes);
  if (!more.empty() && !args.Has("top")) {
    std::printf("(more genomes: --all lists every page)\n");
  }
  return kExitOk;
}

int RunLineage(Context& ctx, Args& args) {
  v1::GetLineageRequest request;
  request.set_genome(args.Positional(0, "GENOME"));
  args.AtMostPositionals(1);
  if (auto v = args.Int("depth", 0, kInt32Max)) {
    request.set_depth(static_cast<int32_t>(*v));
  }
  if (!args.status().ok()) return UsageFailure(ctx, args.status());
  absl::StatusOr<v1::GetLineageResponse> response =
      ctx.client->GetLineage(request, ctx.Call());
  if (!response.ok()) return RpcFailure(response.status());
  if (ctx.json) {
    PrintJson(*response);
    return kExitOk;
  }
  std::vector<v1::Genome> rows = {response->genome()};
  rows.insert(rows.end(), response->ancestors().begin(),
              response->ancestors().end());
  std::printf("%s and %d ancestors (breadth first):\n",
              response->genome().name().c_str(), response->ancestors_size());
  PrintGenomeTable(rows);
  return kExitOk;
}

int RunMutate(Context& ctx, Args& args) {
  v1::MutateRequest request;
  request.set_parent(args.Positional(0, "GENOME"));
  args.AtMostPositionals(1);
  if (auto v = args.Int("count", 0, kInt32Max)) {
    request.set_count(static_cast<int32_t>(*v));
  }
  if (auto v = args.Uint("seed")) request.set_seed(*v);
  if (auto v = args.Double("rate")) {
    request.mutable_breeding()->set_mutation_rate(*v);
  }
  if (auto v = args.Double("sigma")) {
    request.mutable_breeding()->set_mutation_sigma(*v);
  }
  if (!args.status().ok()) return UsageFailure(ctx, args.status());
  absl::StatusOr<v1::MutateResponse> response =
      ctx.client->Mutate(request, ctx.Call());
  if (!response.ok()) return RpcFailure(response.status());
  return PrintGenomes(ctx, *response, response->children());
}

int RunCross(Context& ctx, Args& args) {
  v1::CrossoverRequest request;
  request.add_parents(args.Positional(0, "GENOME (the first parent)"));
  request.add_parents(args.Positional(1, "GENOME (the second parent)"));
  args.AtMostPositionals(2);
  if (auto v = args.Int("count", 0, kInt32Max)) {
    request.set_count(static_cast<int32_t>(*v));
  }
  if (auto v = args.Uint("seed")) request.set_seed(*v);
  if (!args.status().ok()) return UsageFailure(ctx, args.status());
  absl::StatusOr<v1::CrossoverResponse> response =
      ctx.client->Crossover(request, ctx.Call());
  if (!response.ok()) return RpcFailure(response.status());
  return PrintGenomes(ctx, *response, response->children());
}

int RunTransplant(Context& ctx, Args& args) {
  v1::TransplantRequest request;
  request.set_body(args.Positional(0, "BODY (the genome whose body it is)"));
  request.set_motor(
      args.Positional(1, "MOTOR (the genome whose motor program it is)"));
  args.AtMostPositionals(2);
  if (!args.status().ok()) return UsageFailure(ctx, args.status());
  absl::StatusOr<v1::TransplantResponse> response =
      ctx.client->Transplant(request, ctx.Call());
  if (!response.ok()) return RpcFailure(response.status());
  google::protobuf::RepeatedPtrField<v1::Genome> children;
  *children.Add() = response->child();
  return PrintGenomes(ctx, *response, children);
}

}  // namespace

std::vector<Command> GenomeCommands() {
  return {
      {"genome submit",
       "POP --genes a,b,... [--genes ...]",
       "add genomes (one per --genes) to a population's newest generation",
       {{"genes", true, true}},
       RunSubmit},
      {"genome show",
       "GENOME",
       "show a genome: lineage, evaluation, genes",
       {},
       RunShow},
      {"genome list",
       "POP [--generation G] [--top N] [--after GENOME] "
       "[--state pending|running|done|failed] [--all]",
       "list a population's genomes: by id one page (--all: every page), or "
       "the best N by fitness (--top N)",
       {{"generation"}, {"top"}, {"after"}, {"state"}, {"all", false}},
       RunList},
      {"genome lineage",
       "GENOME [--depth D]",
       "a genome's ancestors, breadth first, D generations back (default 3)",
       {{"depth"}},
       RunLineage},
      {"mutate",
       "GENOME [--count N] [--seed S] [--rate R] [--sigma S]",
       "make mutated children of a genome (stored in its population)",
       {{"count"}, {"seed"}, {"rate"}, {"sigma"}},
       RunMutate},
      {"cross",
       "GENOME GENOME [--count N] [--seed S]",
       "make children of two genomes by crossover and mutation",
       {{"count"}, {"seed"}},
       RunCross},
      {"transplant",
       "BODY MOTOR",
       "clip a behaviour: a child with BODY's body and MOTOR's motor program "
       "(any species; stored in BODY's population, both recorded as parents)",
       {},
       RunTransplant},
  };
}

}  // namespace evo::cli
