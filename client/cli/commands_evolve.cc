// evo evolve | watch | cancel
//
// evolve and watch follow the run's progress: a live bar on a terminal, one
// line per progress message otherwise (one JSON object with --json). Ctrl-C
// stops following, not the run (it belongs to the server): evo prints
// "detached; the run goes on (evo watch POP)" on stderr and exits with 130,
// the shell's code for an interrupted command, so scripts can tell that the
// run was not followed to its end. `evo cancel POP` stops the run itself.
#include <cstdint>
#include <cstdio>
#include <functional>
#include <limits>
#include <string>

#include "absl/strings/str_cat.h"
#include "client/cli/commands.h"
#include "client/cli/interrupt.h"
#include "client/cli/output.h"
#include "client/cli/progress.h"

namespace evo::cli {
namespace {

using ProgressCallback = client::EvoClient::Callback<v1::EvolutionProgress>;
using ProgressStream = std::function<absl::Status(const ProgressCallback&)>;

ProgressPrinter::Mode ModeFor(const Context& ctx) {
  if (ctx.json) return ProgressPrinter::Mode::kJson;
  return ctx.stdout_is_tty ? ProgressPrinter::Mode::kBar
                           : ProgressPrinter::Mode::kLines;
}

void PrintDetached(const std::string& population, FILE* out) {
  std::fprintf(out, "detached; the run goes on (evo watch %s)\n",
               population.c_str());
}

// The last line of a followed run, for people.
void PrintSummary(const std::string& population,
                  const std::optional<v1::EvolutionProgress>& last) {
  if (!last.has_value()) {
    std::printf("%s: no progress to show (idle)\n", population.c_str());
    return;
  }
  const v1::EvolutionProgress& p = *last;
  std::string line = absl::StrCat(
      p.state() == v1::IDLE ? "done: " : "stream ended: ", p.population(),
      " at generation ", p.generation(), "/", p.target_generation());
  if (!p.best_genome().empty()) {
    absl::StrAppend(&line, ", best ", p.best_genome(), " fitness ",
                    FormatFitness(p.best_fitness()));
  }
  std::printf("%s\n", line.c_str());
}

// Shows a progress stream to its end, or until Ctrl-C detaches.
int FollowProgress(const Context& ctx, const std::string& population,
                   const ProgressStream& stream) {
  ProgressPrinter printer(ModeFor(ctx));
  absl::Status status;
  {
    CatchInterrupts catching;
    status = stream([&printer](const v1::EvolutionProgress& progress) {
      printer.Show(progress);
      return true;
    });
  }
  printer.Finish();
  if (!status.ok() && Interrupted()) {
    PrintDetached(population, stderr);
    return kExitInterrupted;
  }
  if (!status.ok()) return RpcFailure(status);
  if (!ctx.json) PrintSummary(population, printer.last());
  return kExitOk;
}

int RunEvolve(Context& ctx, Args& args) {
  v1::EvolveRequest request;
  request.set_population(args.Positional(0, "POP"));
  args.AtMostPositionals(1);
  args.Require("generations");
  if (auto v = args.Int("generations", std::numeric_limits<int32_t>::min(),
                        std::numeric_limits<int32_t>::max())) {
    request.set_generations(static_cast<int32_t>(*v));
  }
  request.set_detach(args.Has("detach"));
  if (!args.status().ok()) return UsageFailure(ctx, args.status());
  if (!request.detach()) {
    return FollowProgress(
        ctx, request.population(), [&](const ProgressCallback& on_progress) {
          return ctx.client->Evolve(request, on_progress, ctx.StreamCall());
        });
  }
  // Detached: the server answers with one progress message at once.
  absl::Status status = ctx.client->Evolve(
      request,
      [&ctx](const v1::EvolutionProgress& progress) {
        if (ctx.json) {
          PrintJson(progress);
        } else {
          std::printf("%s\n", ProgressLine(progress).c_str());
        }
        return true;
      },
      ctx.Call());
  if (!status.ok()) return RpcFailure(status);
  if (!ctx.json) PrintDetached(request.population(), stdout);
  return kExitOk;
}

int RunWatch(Context& ctx, Args& args) {
  v1::WatchEvolutionRequest request;
  request.set_population(args.Positional(0, "POP"));
  args.AtMostPositionals(1);
  if (!args.status().ok()) return UsageFailure(ctx, args.status());
  return FollowProgress(ctx, request.population(),
                        [&](const ProgressCallback& on_progress) {
                          return ctx.client->WatchEvolution(
                              request, on_progress, ctx.StreamCall());
                        });
}

int RunCancel(Context& ctx, Args& args) {
  v1::CancelEvolutionRequest request;
  request.set_population(args.Positional(0, "POP"));
  args.AtMostPositionals(1);
  if (!args.status().ok()) return UsageFailure(ctx, args.status());
  absl::StatusOr<v1::Population> population =
      ctx.client->CancelEvolution(request, ctx.Call());
  if (!population.ok()) return RpcFailure(population.status());
  if (ctx.json) {
    PrintJson(*population);
  } else {
    std::printf("%s: %s at generation %lld, target now %lld\n",
                population->name().c_str(),
                v1::EvolutionState_Name(population->state()).c_str(),
                static_cast<long long>(population->generation()),
                static_cast<long long>(population->target_generation()));
  }
  return kExitOk;
}

}  // namespace

std::vector<Command> EvolveCommands() {
  return {
      {"evolve",
       "POP --generations N [--detach]",
       "run N more generations server-side and show the progress (Ctrl-C or "
       "--detach: leave it running; exit 130 after Ctrl-C)",
       {{"generations"}, {"detach", false}},
       RunEvolve},
      {"watch",
       "POP",
       "show a population's evolution progress until it is idle (Ctrl-C: "
       "stop watching, exit 130)",
       {},
       RunWatch},
      {"cancel",
       "POP",
       "stop a population's evolution at the next generation boundary",
       {},
       RunCancel},
  };
}

}  // namespace evo::cli
