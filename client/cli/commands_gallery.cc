// evo publish | gallery | unpublish | branch, and population visibility: the
// shared gallery of published genomes (Picbreeder's publish and branch).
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

constexpr std::pair<absl::string_view, int> kVisibility[] = {
    {"private", v1::PRIVATE}, {"public", v1::PUBLIC}, {"members", v1::MEMBERS}};

void PrintEntry(const v1::GalleryEntry& e) {
  std::printf("%-12s %-14s %-9s %12s  %-12s %s\n", e.name().c_str(),
              e.genome().name().c_str(), e.species().c_str(),
              FormatFitness(e.genome().fitness()).c_str(),
              e.publisher().empty() ? "-" : e.publisher().c_str(),
              e.title().c_str());
}

int RunPublish(Context& ctx, Args& args) {
  v1::PublishRequest request;
  request.set_genome(args.Positional(0, "GENOME"));
  args.AtMostPositionals(1);
  args.Require("title");
  if (auto v = args.String("title")) request.set_title(*v);
  if (!args.status().ok()) return UsageFailure(ctx, args.status());
  absl::StatusOr<v1::GalleryEntry> entry =
      ctx.client->Publish(request, ctx.Call());
  if (!entry.ok()) return RpcFailure(entry.status());
  if (ctx.json) {
    PrintJson(*entry);
  } else {
    std::printf("published %s as %s: \"%s\"\n", entry->genome().name().c_str(),
                entry->name().c_str(), entry->title().c_str());
  }
  return kExitOk;
}

int RunGallery(Context& ctx, Args& args) {
  args.AtMostPositionals(0);
  v1::ListGalleryRequest request;
  if (auto v = args.String("species")) request.set_species(*v);
  const int64_t limit =
      args.Int("limit", 1, std::numeric_limits<int32_t>::max()).value_or(50);
  if (!args.status().ok()) return UsageFailure(ctx, args.status());
  std::vector<v1::GalleryEntry> entries;
  while (static_cast<int64_t>(entries.size()) < limit) {
    request.set_page_size(static_cast<int32_t>(
        std::min<int64_t>(1000, limit - static_cast<int64_t>(entries.size()))));
    absl::StatusOr<v1::ListGalleryResponse> page =
        ctx.client->ListGallery(request, ctx.Call());
    if (!page.ok()) return RpcFailure(page.status());
    entries.insert(entries.end(), page->entries().begin(),
                   page->entries().end());
    request.set_page_token(page->next_page_token());
    if (request.page_token().empty()) break;
  }
  if (ctx.json) {
    for (const v1::GalleryEntry& e : entries) PrintJson(e);
    return kExitOk;
  }
  if (entries.empty()) {
    std::printf("the gallery is empty\n");
    return kExitOk;
  }
  std::printf("%-12s %-14s %-9s %12s  %-12s %s\n", "entry", "genome", "species",
              "fitness", "publisher", "title");
  for (const v1::GalleryEntry& e : entries) PrintEntry(e);
  return kExitOk;
}

int RunUnpublish(Context& ctx, Args& args) {
  v1::UnpublishRequest request;
  request.set_entry(args.Positional(0, "ENTRY"));
  args.AtMostPositionals(1);
  if (!args.status().ok()) return UsageFailure(ctx, args.status());
  absl::StatusOr<v1::UnpublishResponse> done =
      ctx.client->Unpublish(request, ctx.Call());
  if (!done.ok()) return RpcFailure(done.status());
  return kExitOk;
}

int RunBranch(Context& ctx, Args& args) {
  v1::BranchRequest request;
  request.set_source(args.Positional(0, "SOURCE"));
  args.AtMostPositionals(1);
  if (auto v = args.Int("size", 0, std::numeric_limits<int32_t>::max())) {
    request.set_size(static_cast<int32_t>(*v));
  }
  if (auto v = args.Int("seed", 0, std::numeric_limits<int64_t>::max())) {
    request.set_seed(static_cast<uint64_t>(*v));
  }
  if (auto v = args.String("name")) request.set_display_name(*v);
  if (auto v = args.Choice("visibility", kVisibility)) {
    request.set_visibility(static_cast<v1::Visibility>(*v));
  }
  if (!args.status().ok()) return UsageFailure(ctx, args.status());
  absl::StatusOr<v1::Population> population =
      ctx.client->Branch(request, ctx.Call());
  if (!population.ok()) return RpcFailure(population.status());
  if (ctx.json) {
    PrintJson(*population);
  } else {
    PrintPopulation(*population);
  }
  return kExitOk;
}

int RunVisibility(Context& ctx, Args& args) {
  v1::UpdatePopulationRequest request;
  request.set_population(args.Positional(0, "POP"));
  const std::string word = args.Positional(1, "private|members|public");
  args.AtMostPositionals(2);
  if (!args.status().ok()) return UsageFailure(ctx, args.status());
  bool known = false;
  for (const auto& [name, value] : kVisibility) {
    if (word != name) continue;
    request.set_visibility(static_cast<v1::Visibility>(value));
    known = true;
  }
  if (!known) {
    return UsageFailure(ctx, absl::InvalidArgumentError(absl::StrCat(
                                 "visibility \"", word,
                                 "\" is not one of private, members, public")));
  }
  absl::StatusOr<v1::Population> population =
      ctx.client->UpdatePopulation(request, ctx.Call());
  if (!population.ok()) return RpcFailure(population.status());
  if (ctx.json) {
    PrintJson(*population);
  } else {
    PrintPopulation(*population);
  }
  return kExitOk;
}

}  // namespace

std::vector<Command> GalleryCommands() {
  return {
      {"publish",
       "GENOME --title TEXT",
       "publish an evaluated genome to the shared gallery (everyone can then "
       "see and branch it)",
       {{"title"}},
       RunPublish},
      {"gallery",
       "[--species S] [--limit N]",
       "list the published genomes, newest first",
       {{"species"}, {"limit"}},
       RunGallery},
      {"unpublish",
       "ENTRY",
       "withdraw a gallery entry (its publisher or the population's owner)",
       {},
       RunUnpublish},
      {"branch",
       "SOURCE [--size N] [--seed K] [--name TEXT] "
       "[--visibility private|members|public]",
       "start your own population from a published genome (gallery/N) or a "
       "genome you can read; its lineage is kept",
       {{"size"}, {"seed"}, {"name"}, {"visibility"}},
       RunBranch},
      {"population visibility",
       "POP private|members|public",
       "change who may see your population (members: its sessions' members)",
       {},
       RunVisibility},
  };
}

}  // namespace evo::cli
