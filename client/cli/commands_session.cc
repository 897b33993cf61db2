// evo session create | invite | join | show | vote | pick | advance | watch |
//             list | leave | remove | delete
#include <cstdint>
#include <cstdio>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "client/cli/commands.h"
#include "client/cli/interrupt.h"
#include "client/cli/output.h"

namespace evo::cli {
namespace {

constexpr int64_t kInt32Max = std::numeric_limits<int32_t>::max();
constexpr std::pair<absl::string_view, int> kRole[] = {
    {"breeder", v1::BREEDER}, {"watcher", v1::WATCHER}};

// "sessions/3" from "sessions/3" or "3".
std::string SessionName(const std::string& text) {
  return absl::StartsWith(text, "sessions/") ? text
                                             : absl::StrCat("sessions/", text);
}

void PrintSession(const v1::Session& s) {
  std::printf("%s on %s (owner %s), generation %lld\n", s.name().c_str(),
              s.population().c_str(), s.owner().c_str(),
              static_cast<long long>(s.generation()));
  std::printf("vote_weight %s, picks_only %s, brood_size %d\n",
              FormatDouble(s.vote_weight()).c_str(),
              s.picks_only() ? "yes" : "no", s.brood_size());
  if (!s.join_code().empty()) {
    std::printf("join code %s\n", s.join_code().c_str());
  }
  for (const v1::SessionMember& m : s.members()) {
    std::printf("  %s %s\n", m.user().c_str(),
                m.role() == v1::WATCHER ? "watcher" : "breeder");
  }
}

int Finish(const Context& ctx, const absl::StatusOr<v1::Session>& session) {
  if (!session.ok()) return RpcFailure(session.status());
  if (ctx.json) {
    PrintJson(*session);
  } else {
    PrintSession(*session);
  }
  return kExitOk;
}

int RunCreate(Context& ctx, Args& args) {
  v1::CreateSessionRequest request;
  request.set_population(args.Positional(0, "POP"));
  args.AtMostPositionals(1);
  if (auto v = args.Double("vote-weight")) request.set_vote_weight(*v);
  request.set_picks_only(args.Has("picks-only"));
  if (auto v = args.Int("brood-size", 1, kInt32Max)) {
    request.set_brood_size(static_cast<int32_t>(*v));
  }
  if (!args.status().ok()) return UsageFailure(ctx, args.status());
  return Finish(ctx, ctx.client->CreateSession(request, ctx.Call()));
}

int RunInvite(Context& ctx, Args& args) {
  v1::InviteToSessionRequest request;
  request.set_session(SessionName(args.Positional(0, "SESSION")));
  request.set_user(args.Positional(1, "USER"));
  args.AtMostPositionals(2);
  if (auto v = args.Choice("role", kRole)) {
    request.set_role(static_cast<v1::SessionRole>(*v));
  }
  if (!args.status().ok()) return UsageFailure(ctx, args.status());
  return Finish(ctx, ctx.client->InviteToSession(request, ctx.Call()));
}

int RunJoin(Context& ctx, Args& args) {
  v1::JoinSessionRequest request;
  request.set_join_code(args.Positional(0, "CODE"));
  args.AtMostPositionals(1);
  if (!args.status().ok()) return UsageFailure(ctx, args.status());
  return Finish(ctx, ctx.client->JoinSession(request, ctx.Call()));
}

int RunRotateCode(Context& ctx, Args& args) {
  v1::RotateJoinCodeRequest request;
  request.set_session(SessionName(args.Positional(0, "SESSION")));
  args.AtMostPositionals(1);
  if (!args.status().ok()) return UsageFailure(ctx, args.status());
  return Finish(ctx, ctx.client->RotateJoinCode(request, ctx.Call()));
}

int RunShow(Context& ctx, Args& args) {
  const std::string name = SessionName(args.Positional(0, "SESSION"));
  args.AtMostPositionals(1);
  if (!args.status().ok()) return UsageFailure(ctx, args.status());
  v1::GetSessionRequest get;
  get.set_session(name);
  absl::StatusOr<v1::Session> session = ctx.client->GetSession(get, ctx.Call());
  if (!session.ok()) return RpcFailure(session.status());
  v1::ListBroodRequest request;
  request.set_session(name);
  request.set_page_size(1000);
  absl::StatusOr<v1::ListBroodResponse> brood =
      ctx.client->ListBrood(request, ctx.Call());
  if (!brood.ok()) return RpcFailure(brood.status());
  if (ctx.json) {
    // One object: {"session": Session, "brood": [BroodMember, ...]}.
    std::vector<std::string> members;
    for (const v1::BroodMember& m : brood->brood()) members.push_back(ToJson(m));
    std::printf("{\"session\":%s,\"brood\":[%s]}\n", ToJson(*session).c_str(),
                absl::StrJoin(members, ",").c_str());
    return kExitOk;
  }
  PrintSession(*session);
  std::printf("%-14s %12s %4s %4s %5s %4s %4s\n", "genome", "fitness", "up",
              "down", "picks", "mine", "pick");
  for (const v1::BroodMember& m : brood->brood()) {
    std::printf("%-14s %12s %4d %4d %5d %+4d %4s\n", m.genome().name().c_str(),
                FormatFitness(m.genome().fitness()).c_str(), m.up_votes(),
                m.down_votes(), m.picks(), m.my_vote(),
                m.my_pick() ? "yes" : "");
  }
  return kExitOk;
}

// VALUE: -1, 0 or +1 (also "+0", "-0").
absl::StatusOr<int32_t> ParseVoteValue(absl::string_view text) {
  for (const auto& [spelling, value] :
       std::vector<std::pair<absl::string_view, int32_t>>{
           {"-1", -1}, {"0", 0}, {"+0", 0}, {"-0", 0}, {"1", 1}, {"+1", 1}}) {
    if (text == spelling) return value;
  }
  return absl::InvalidArgumentError(absl::StrCat(
      "VALUE is \"", text, "\"; it must be +1, -1, or 0 to withdraw a vote"));
}

int RunVote(Context& ctx, Args& args) {
  v1::VoteRequest request;
  request.set_session(SessionName(args.Positional(0, "SESSION")));
  request.set_genome(args.Positional(1, "GENOME"));
  const std::string value = args.Positional(2, "VALUE");
  args.AtMostPositionals(3);
  if (!args.status().ok()) return UsageFailure(ctx, args.status());
  const absl::StatusOr<int32_t> parsed = ParseVoteValue(value);
  if (!parsed.ok()) return UsageFailure(ctx, parsed.status());
  request.set_value(*parsed);
  absl::StatusOr<v1::VoteResponse> voted =
      ctx.client->Vote(request, ctx.Call());
  if (!voted.ok()) return RpcFailure(voted.status());
  // The confirmation: the vote as it now stands (JSON: the request).
  if (ctx.json) {
    PrintJson(request);
  } else if (*parsed == 0) {
    std::printf("withdrew your vote on %s in %s\n", request.genome().c_str(),
                request.session().c_str());
  } else {
    std::printf("voted %s on %s in %s\n", *parsed > 0 ? "+1" : "-1",
                request.genome().c_str(), request.session().c_str());
  }
  return kExitOk;
}

int RunPick(Context& ctx, Args& args) {
  v1::PickRequest request;
  request.set_session(SessionName(args.Positional(0, "SESSION")));
  request.set_genome(args.Positional(1, "GENOME"));
  args.AtMostPositionals(2);
  request.set_picked(!args.Has("unpick"));
  if (!args.status().ok()) return UsageFailure(ctx, args.status());
  absl::StatusOr<v1::PickResponse> picked =
      ctx.client->Pick(request, ctx.Call());
  if (!picked.ok()) return RpcFailure(picked.status());
  if (ctx.json) {
    PrintJson(request);
  } else {
    std::printf("%s %s in %s\n", request.picked() ? "picked" : "unpicked",
                request.genome().c_str(), request.session().c_str());
  }
  return kExitOk;
}

// Without --generation, the session's current generation (read first): the
// usual case of "breed the next one now". With it, only if N is current.
int RunAdvance(Context& ctx, Args& args) {
  v1::AdvanceRequest request;
  request.set_session(SessionName(args.Positional(0, "SESSION")));
  args.AtMostPositionals(1);
  if (auto v = args.Int("generation", 0, std::numeric_limits<int64_t>::max())) {
    request.set_expected_generation(*v);
  }
  if (!args.status().ok()) return UsageFailure(ctx, args.status());
  if (!args.Has("generation")) {
    v1::GetSessionRequest get;
    get.set_session(request.session());
    absl::StatusOr<v1::Session> current = ctx.client->GetSession(get, ctx.Call());
    if (!current.ok()) return RpcFailure(current.status());
    request.set_expected_generation(current->generation());
  }
  absl::StatusOr<v1::Session> advanced =
      ctx.client->Advance(request, ctx.Call());
  if (advanced.ok() && !ctx.json) {
    std::printf("advanced %s from generation %lld to %lld\n",
                advanced->name().c_str(),
                static_cast<long long>(request.expected_generation()),
                static_cast<long long>(advanced->generation()));
  }
  return Finish(ctx, advanced);
}

int RunList(Context& ctx, Args& args) {
  args.AtMostPositionals(0);
  if (!args.status().ok()) return UsageFailure(ctx, args.status());
  v1::ListSessionsRequest request;
  request.set_page_size(1000);
  std::vector<v1::Session> sessions;
  do {
    absl::StatusOr<v1::ListSessionsResponse> page =
        ctx.client->ListSessions(request, ctx.Call());
    if (!page.ok()) return RpcFailure(page.status());
    for (const v1::Session& s : page->sessions()) sessions.push_back(s);
    request.set_page_token(page->next_page_token());
  } while (!request.page_token().empty());
  for (const v1::Session& s : sessions) {
    if (ctx.json) {
      PrintJson(s);
      continue;
    }
    std::printf("%-14s %-16s owner %-12s generation %lld, %d members\n",
                s.name().c_str(), s.population().c_str(), s.owner().c_str(),
                static_cast<long long>(s.generation()), s.members_size());
  }
  return kExitOk;
}

// leave: the caller; remove: another member (the owner only).
int RunLeaveOrRemove(Context& ctx, Args& args, bool remove) {
  v1::LeaveSessionRequest request;
  request.set_session(SessionName(args.Positional(0, "SESSION")));
  if (remove) request.set_user(args.Positional(1, "USER"));
  args.AtMostPositionals(remove ? 2 : 1);
  if (!args.status().ok()) return UsageFailure(ctx, args.status());
  absl::StatusOr<v1::Session> session =
      ctx.client->LeaveSession(request, ctx.Call());
  if (!session.ok() || !remove) {
    if (!session.ok()) return RpcFailure(session.status());
    if (ctx.json) PrintJson(*session);
    return kExitOk;
  }
  return Finish(ctx, session);
}

int RunLeave(Context& ctx, Args& args) {
  return RunLeaveOrRemove(ctx, args, false);
}
int RunRemove(Context& ctx, Args& args) {
  return RunLeaveOrRemove(ctx, args, true);
}

int RunDelete(Context& ctx, Args& args) {
  v1::DeleteSessionRequest request;
  request.set_session(SessionName(args.Positional(0, "SESSION")));
  args.AtMostPositionals(1);
  if (!args.status().ok()) return UsageFailure(ctx, args.status());
  absl::StatusOr<v1::DeleteSessionResponse> deleted =
      ctx.client->DeleteSession(request, ctx.Call());
  if (!deleted.ok()) return RpcFailure(deleted.status());
  return kExitOk;
}

// One event as a line: "#15 12:00:01Z vote bob +1 genomes/12 (generation 3)".
std::string EventLine(const v1::SessionEvent& e) {
  const std::string head =
      absl::StrCat("#", e.id(), " ", FormatTime(e.time()), " ");
  const std::string generation =
      absl::StrCat(" (generation ", e.generation(), ")");
  const std::string role = e.role() == v1::WATCHER ? "watcher" : "breeder";
  const std::string actor = e.actor().empty() ? "evolve" : e.actor();
  switch (e.kind()) {
    case v1::SNAPSHOT:
      return absl::StrCat(head, "watching ", e.session().name(), " on ",
                          e.session().population(), ", ",
                          e.session().members_size(), " members", generation);
    case v1::CREATED:
      return absl::StrCat(head, "created by ", actor, generation);
    case v1::JOINED:
      return absl::StrCat(head, "joined ", e.subject(), " as ", role,
                          e.actor() == e.subject()
                              ? ""
                              : absl::StrCat(" (invited by ", actor, ")"));
    case v1::ROLE_CHANGED:
      return absl::StrCat(head, "role ", e.subject(), " is now ", role);
    case v1::LEFT:
      return absl::StrCat(head, "left ", e.subject(),
                          e.actor() == e.subject()
                              ? ""
                              : absl::StrCat(" (removed by ", actor, ")"));
    case v1::VOTE:
      return absl::StrCat(head, "vote ", actor, " ",
                          e.value() > 0 ? "+1" : (e.value() < 0 ? "-1" : "0"),
                          " ", e.genome(), generation);
    case v1::PICK:
      return absl::StrCat(head, e.value() ? "pick " : "unpick ", actor, " ",
                          e.genome(), generation);
    case v1::ADVANCED:
      return absl::StrCat(head, "advanced by ", actor, " to generation ",
                          e.generation());
    case v1::PROGRESS:
      return absl::StrCat(
          FormatTime(e.time()), " progress generation ",
          e.progress().generation(), "/", e.progress().target_generation(),
          ", ", e.progress().evaluated(), "/", e.progress().members(),
          " evaluated, best ", FormatFitness(e.progress().best_fitness()));
    default:
      return absl::StrCat(head, "event ", static_cast<int>(e.kind()));
  }
}

int RunWatch(Context& ctx, Args& args) {
  v1::WatchSessionRequest request;
  request.set_session(SessionName(args.Positional(0, "SESSION")));
  args.AtMostPositionals(1);
  if (auto v = args.Int("after", 0, std::numeric_limits<int64_t>::max())) {
    request.set_after_event(*v);
  }
  const std::optional<int64_t> max_events =
      args.Int("max-events", 1, std::numeric_limits<int64_t>::max());
  const std::optional<int64_t> until =
      args.Int("until-generation", 0, std::numeric_limits<int64_t>::max());
  const bool progress = !args.Has("no-progress");
  if (!args.status().ok()) return UsageFailure(ctx, args.status());
  int64_t seen = 0;
  absl::Status status;
  {
    CatchInterrupts catching;
    status = ctx.client->WatchSession(
        request,
        [&](const v1::SessionEvent& e) {
          if (e.kind() == v1::PROGRESS && !progress) return true;
          if (ctx.json) {
            PrintJson(e);
          } else {
            std::printf("%s\n", EventLine(e).c_str());
          }
          std::fflush(stdout);
          if (e.kind() != v1::PROGRESS && e.kind() != v1::SNAPSHOT) ++seen;
          if (max_events.has_value() && seen >= *max_events) return false;
          return !(until.has_value() && e.generation() >= *until);
        },
        ctx.StreamCall());
  }
  if (!status.ok() && Interrupted()) return kExitInterrupted;
  if (!status.ok()) return RpcFailure(status);
  return kExitOk;
}

}  // namespace

std::vector<Command> SessionCommands() {
  return {
      {"session create",
       "POP [--vote-weight W] [--picks-only] [--brood-size N]",
       "start a breeding session on your population (prints its join code)",
       {{"vote-weight"}, {"picks-only", false}, {"brood-size"}},
       RunCreate},
      {"session invite",
       "SESSION USER [--role breeder|watcher]",
       "add a user to your session, or change its role",
       {{"role"}},
       RunInvite},
      {"session join",
       "CODE",
       "join a session (as a breeder, or with the role you had when you left)",
       {},
       RunJoin},
      {"session rotate-code",
       "SESSION",
       "give your session a new join code; the old one stops working",
       {},
       RunRotateCode},
      {"session show",
       "SESSION",
       "show a session and its brood with the votes",
       {},
       RunShow},
      {"session vote",
       "SESSION GENOME +1|-1|0",
       "vote on a genome of the current generation (0 withdraws)",
       {},
       RunVote},
      {"session pick",
       "SESSION GENOME [--unpick]",
       "pick (or unpick) a genome of the current generation",
       {{"unpick", false}},
       RunPick},
      {"session advance",
       "SESSION [--generation N]",
       "breed the next generation now (with --generation: only if N is the "
       "current one)",
       {{"generation"}},
       RunAdvance},
      {"session watch",
       "SESSION [--after EVENT_ID] [--max-events N] [--until-generation G] "
       "[--no-progress]",
       "follow a session live: joins, votes, picks, advances and progress",
       {{"after"},
        {"max-events"},
        {"until-generation"},
        {"no-progress", false}},
       RunWatch},
      {"session list",
       "",
       "list the sessions you are a member of",
       {},
       RunList},
      {"session leave", "SESSION", "leave a session", {}, RunLeave},
      {"session remove",
       "SESSION USER",
       "remove a member from your session",
       {},
       RunRemove},
      {"session delete", "SESSION", "delete your session", {}, RunDelete},
  };
}

}  // namespace evo::cli
