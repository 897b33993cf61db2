// EvoService: breeding sessions (CreateSession, InviteToSession, JoinSession,
// RotateJoinCode, GetSession, ListBrood, Vote, Pick, Advance). The rules are
// in evo.proto.
#include <algorithm>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/time/time.h"
#include "google/protobuf/util/time_util.h"
#include "server/evolution/breeding.h"
#include "server/service/access.h"
#include "server/service/convert.h"
#include "server/service/evo_service.h"
#include "server/service/names.h"
#include "server/service/page_token.h"

namespace evo::service {
namespace {

constexpr int kDefaultBroodSize = 12;
constexpr int kMaxBroodSize = 1000;

std::optional<storage::SessionRole> FindRole(
    const storage::SessionRecord& session, const std::string& user) {
  for (const storage::SessionMember& m : session.members) {
    if (m.user == user) return m.role;
  }
  return std::nullopt;
}

// The session if the caller is a member (anonymous callers are members of
// every session); otherwise NOT_FOUND as for a missing id.
absl::StatusOr<storage::SessionRecord> MemberSession(storage::Store* store,
                                                     const Caller& caller,
                                                     absl::string_view name) {
  absl::StatusOr<int64_t> id = ParseSessionName(name, "session");
  if (!id.ok()) return id.status();
  absl::StatusOr<storage::SessionRecord> session = store->GetSession(*id);
  if (!session.ok()) return session.status();
  if (!caller.user.empty() && !FindRole(*session, caller.user).has_value()) {
    return absl::NotFoundError(
        absl::StrCat("session ", *id, " does not exist"));
  }
  return session;
}

// As MemberSession, and PERMISSION_DENIED unless the caller is a breeder.
absl::StatusOr<storage::SessionRecord> BreederSession(
    storage::Store* store, const Caller& caller, absl::string_view name,
    absl::string_view action) {
  absl::StatusOr<storage::SessionRecord> session =
      MemberSession(store, caller, name);
  if (!session.ok() || caller.user.empty()) return session;
  if (FindRole(*session, caller.user) != storage::SessionRole::kBreeder) {
    return absl::PermissionDeniedError(
        absl::StrCat(caller.user, " is a watcher of ", SessionName(session->id),
                     " and cannot ", action));
  }
  return session;
}

absl::Status FillSession(storage::Store* store, const Caller& caller,
                         const storage::SessionRecord& session,
                         v1::Session* proto) {
  absl::StatusOr<storage::PopulationRecord> population =
      store->GetPopulation(session.population_id);
  if (!population.ok()) return population.status();
  proto->set_name(SessionName(session.id));
  proto->set_population(PopulationName(session.population_id));
  proto->set_owner(session.owner);
  if (caller.user == session.owner) proto->set_join_code(session.join_code);
  for (const storage::SessionMember& m : session.members) {
    v1::SessionMember* member = proto->add_members();
    member->set_user(m.user);
    member->set_role(m.role == storage::SessionRole::kWatcher ? v1::WATCHER
                                                              : v1::BREEDER);
  }
  proto->set_vote_weight(session.vote_weight);
  proto->set_picks_only(session.picks_only);
  proto->set_brood_size(session.brood_size);
  proto->set_generation(population->generation);
  return absl::OkStatus();
}

// The session `caller` (who may write the population) asks for. Its owner is
// the caller: the population's owner, or anyone for an ownerless population.
absl::StatusOr<storage::SessionRecord> NewSessionRecord(
    const Caller& caller, const v1::CreateSessionRequest& request,
    const storage::PopulationRecord& population) {
  storage::SessionRecord s;
  s.population_id = population.id;
  s.owner = caller.user;
  absl::StatusOr<std::string> code = NewJoinCode();
  if (!code.ok()) return code.status();
  s.join_code = *std::move(code);
  s.vote_weight = request.has_vote_weight() ? request.vote_weight() : 1.0;
  s.picks_only = request.picks_only();
  s.brood_size =
      request.brood_size() == 0 ? kDefaultBroodSize : request.brood_size();
  if (s.brood_size < 1 || s.brood_size > kMaxBroodSize) {
    return absl::InvalidArgumentError(
        absl::StrCat("brood_size is ", s.brood_size, "; it must be in [1, ",
                     kMaxBroodSize, "]"));
  }
  evolution::BreedingSettings breeding = population.breeding;
  breeding.vote_weight = s.vote_weight;
  breeding.picks_only = s.picks_only;
  absl::Status valid =
      evolution::ValidateBreedingSettings(breeding, population.size);
  if (!valid.ok()) return valid;
  return s;
}

}  // namespace

grpc::Status EvoService::CreateSession(grpc::ServerContext* context,
                                       const v1::CreateSessionRequest* request,
                                       v1::Session* response) {
  EVO_AUTHENTICATE(caller, context);
  EVO_GRPC_ASSIGN_OR_RETURN(
      int64_t id, ParsePopulationName(request->population(), "population"));
  EVO_GRPC_ASSIGN_OR_RETURN(
      storage::PopulationRecord population,
      WritablePopulation(store_, caller, id, "create a session on"));
  EVO_GRPC_ASSIGN_OR_RETURN(storage::SessionRecord record,
                            NewSessionRecord(caller, *request, population));
  EVO_GRPC_ASSIGN_OR_RETURN(storage::SessionRecord session,
                            store_->CreateSession(record));
  return ToGrpc(FillSession(store_, caller, session, response));
}

grpc::Status EvoService::InviteToSession(
    grpc::ServerContext* context, const v1::InviteToSessionRequest* request,
    v1::Session* response) {
  EVO_AUTHENTICATE(caller, context);
  EVO_GRPC_ASSIGN_OR_RETURN(storage::SessionRecord session,
                            MemberSession(store_, caller, request->session()));
  if (!caller.user.empty() && caller.user != session.owner) {
    return ToGrpc(absl::PermissionDeniedError(
        absl::StrCat("only its owner (", session.owner, ") can invite to ",
                     SessionName(session.id))));
  }
  if (request->user().empty()) {
    return ToGrpc(absl::InvalidArgumentError("user is required"));
  }
  if (request->role() != v1::SESSION_ROLE_UNSPECIFIED &&
      request->role() != v1::BREEDER && request->role() != v1::WATCHER) {
    return ToGrpc(absl::InvalidArgumentError(
        absl::StrCat("role ", static_cast<int>(request->role()),
                     " is not BREEDER (1) or WATCHER (2)")));
  }
  const storage::SessionRole role = request->role() == v1::WATCHER
                                        ? storage::SessionRole::kWatcher
                                        : storage::SessionRole::kBreeder;
  EVO_GRPC_ASSIGN_OR_RETURN(
      storage::SessionRecord updated,
      store_->SetSessionMember(session.id, {request->user(), role},
                               caller.user));
  engine_->Touch(session.population_id);
  return ToGrpc(FillSession(store_, caller, updated, response));
}

grpc::Status EvoService::JoinSession(grpc::ServerContext* context,
                                     const v1::JoinSessionRequest* request,
                                     v1::Session* response) {
  EVO_AUTHENTICATE(caller, context);
  if (request->join_code().empty()) {
    return ToGrpc(absl::InvalidArgumentError("join_code is required"));
  }
  // The anonymous caller of single-user mode is in every session already.
  EVO_GRPC_ASSIGN_OR_RETURN(
      storage::SessionRecord session,
      caller.user.empty()
          ? store_->FindSessionByJoinCode(request->join_code())
          : store_->JoinSessionByCode(request->join_code(), caller.user));
  engine_->Touch(session.population_id);
  return ToGrpc(FillSession(store_, caller, session, response));
}

grpc::Status EvoService::GetSession(grpc::ServerContext* context,
                                    const v1::GetSessionRequest* request,
                                    v1::Session* response) {
  EVO_AUTHENTICATE(caller, context);
  EVO_GRPC_ASSIGN_OR_RETURN(storage::SessionRecord session,
                            MemberSession(store_, caller, request->session()));
  return ToGrpc(FillSession(store_, caller, session, response));
}

grpc::Status EvoService::Vote(grpc::ServerContext* context,
                              const v1::VoteRequest* request,
                              v1::VoteResponse* /*response*/) {
  EVO_AUTHENTICATE(caller, context);
  EVO_GRPC_ASSIGN_OR_RETURN(
      storage::SessionRecord session,
      BreederSession(store_, caller, request->session(), "vote"));
  EVO_GRPC_ASSIGN_OR_RETURN(int64_t genome,
                            ParseGenomeName(request->genome(), "genome"));
  if (request->value() < -1 || request->value() > 1) {
    return ToGrpc(absl::InvalidArgumentError(absl::StrCat(
        "value is ", request->value(), "; it must be +1, -1 or 0")));
  }
  // A genome the caller cannot read is NOT_FOUND, as a missing one: the
  // store's "not in the current generation" would reveal that it exists.
  if (auto readable = ReadableGenome(store_, caller, genome); !readable.ok()) {
    return ToGrpc(readable.status());
  }
  absl::Status voted =
      store_->SetVote(session.id, genome, caller.user, request->value());
  if (voted.ok()) engine_->Touch(session.population_id);
  return ToGrpc(voted);
}

grpc::Status EvoService::Pick(grpc::ServerContext* context,
                              const v1::PickRequest* request,
                              v1::PickResponse* /*response*/) {
  EVO_AUTHENTICATE(caller, context);
  EVO_GRPC_ASSIGN_OR_RETURN(
      storage::SessionRecord session,
      BreederSession(store_, caller, request->session(), "pick"));
  EVO_GRPC_ASSIGN_OR_RETURN(int64_t genome,
                            ParseGenomeName(request->genome(), "genome"));
  if (auto readable = ReadableGenome(store_, caller, genome); !readable.ok()) {
    return ToGrpc(readable.status());
  }
  absl::Status picked =
      store_->SetPick(session.id, genome, caller.user, request->picked());
  if (picked.ok()) engine_->Touch(session.population_id);
  return ToGrpc(picked);
}

grpc::Status EvoService::Advance(grpc::ServerContext* context,
                                 const v1::AdvanceRequest* request,
                                 v1::Session* response) {
  EVO_AUTHENTICATE(caller, context);
  EVO_GRPC_ASSIGN_OR_RETURN(
      storage::SessionRecord session,
      BreederSession(store_, caller, request->session(), "advance"));
  EVO_GRPC_ASSIGN_OR_RETURN(
      std::vector<storage::GenomeRecord> children,
      store_->AdvanceNow(session.population_id, request->expected_generation(),
                         BreedNext, caller.user, WriteQuota()));
  EVO_GRPC_ASSIGN_OR_RETURN(storage::PopulationRecord population,
                            store_->GetPopulation(session.population_id));
  engine_->Enqueue(population, children);
  engine_->Kick(session.population_id).IgnoreError();
  return ToGrpc(FillSession(store_, caller, session, response));
}

namespace {

// Tallies of the ballots into the brood members of `genomes`.
void FillBrood(const std::vector<storage::GenomeRecord>& genomes,
               const storage::PopulationRecord& population,
               const std::vector<storage::Ballot>& ballots,
               const std::string& caller, v1::ListBroodResponse* response) {
  std::map<int64_t, v1::BroodMember*> by_id;
  for (const storage::GenomeRecord& g : genomes) {
    v1::BroodMember* member = response->add_brood();
    GenomeToProto(g, population, member->mutable_genome());
    by_id[g.id] = member;
  }
  for (const storage::Ballot& b : ballots) {
    auto it = by_id.find(b.genome_id);
    if (it == by_id.end()) continue;
    v1::BroodMember* m = it->second;
    if (b.value > 0) m->set_up_votes(m->up_votes() + 1);
    if (b.value < 0) m->set_down_votes(m->down_votes() + 1);
    m->set_points(m->up_votes() - m->down_votes());
    if (b.picked) m->set_picks(m->picks() + 1);
    if (b.user == caller) {
      m->set_my_vote(b.value);
      m->set_my_pick(b.picked);
    }
  }
}

}  // namespace

grpc::Status EvoService::ListBrood(grpc::ServerContext* context,
                                   const v1::ListBroodRequest* request,
                                   v1::ListBroodResponse* response) {
  EVO_AUTHENTICATE(caller, context);
  EVO_GRPC_ASSIGN_OR_RETURN(storage::SessionRecord session,
                            MemberSession(store_, caller, request->session()));
  EVO_GRPC_ASSIGN_OR_RETURN(int size, PageSize(request->page_size()));
  if (request->page_size() == 0) size = session.brood_size;
  EVO_GRPC_ASSIGN_OR_RETURN(storage::PopulationRecord population,
                            store_->GetPopulation(session.population_id));
  const std::string query =
      absl::StrCat("brood/", session.id, "/", population.generation);
  storage::GenomeQuery genomes_query;
  genomes_query.population_id = population.id;
  genomes_query.generation = population.generation;
  genomes_query.limit = size + 1;
  EVO_GRPC_ASSIGN_OR_RETURN(genomes_query.after_id,
                            PageStartId(request->page_token(), query));
  EVO_GRPC_ASSIGN_OR_RETURN(std::vector<storage::GenomeRecord> genomes,
                            store_->ListGenomes(genomes_query));
  const bool more = genomes.size() > static_cast<size_t>(size);
  if (more) genomes.resize(size);
  EVO_GRPC_ASSIGN_OR_RETURN(
      std::vector<storage::Ballot> ballots,
      store_->ListBallots(population.id, population.generation));
  FillBrood(genomes, population, ballots, caller.user, response);
  response->set_generation(population.generation);
  if (more) {
    response->set_next_page_token(
        EncodePageToken(query, {.last_id = genomes.back().id}));
  }
  return grpc::Status::OK;
}

}  // namespace evo::service

namespace evo::service {
namespace {

constexpr int kEventsPerRead = 500;
// A watcher re-reads the store at least this often, so that events written by
// another server on the same database (a future fleet) reach it too.
constexpr absl::Duration kWatchPoll = absl::Seconds(1);
// PROGRESS events: at most 10 a second, the latest state only.
constexpr absl::Duration kMinProgressInterval = absl::Milliseconds(100);

// The session only if `caller` owns it (or is anonymous); NOT_FOUND as
// MemberSession for strangers, PERMISSION_DENIED for other members.
absl::StatusOr<storage::SessionRecord> OwnedSession(storage::Store* store,
                                                    const Caller& caller,
                                                    absl::string_view name,
                                                    absl::string_view action) {
  absl::StatusOr<storage::SessionRecord> session =
      MemberSession(store, caller, name);
  if (!session.ok() || caller.user.empty() || caller.user == session->owner) {
    return session;
  }
  return absl::PermissionDeniedError(
      absl::StrCat("only its owner (", session->owner, ") can ", action, " ",
                   SessionName(session->id)));
}

}  // namespace

grpc::Status EvoService::ListSessions(grpc::ServerContext* context,
                                      const v1::ListSessionsRequest* request,
                                      v1::ListSessionsResponse* response) {
  EVO_AUTHENTICATE(caller, context);
  EVO_GRPC_ASSIGN_OR_RETURN(int page_size, PageSize(request->page_size()));
  constexpr absl::string_view kQuery = "sessions";
  EVO_GRPC_ASSIGN_OR_RETURN(int64_t after,
                            PageStartId(request->page_token(), kQuery));
  EVO_GRPC_ASSIGN_OR_RETURN(
      std::vector<storage::SessionRecord> page,
      store_->ListSessions(caller.user, after, page_size + 1));
  const bool more = page.size() > static_cast<size_t>(page_size);
  if (more) page.pop_back();
  for (const storage::SessionRecord& session : page) {
    EVO_GRPC_RETURN_IF_ERROR(
        FillSession(store_, caller, session, response->add_sessions()));
  }
  if (more) {
    response->set_next_page_token(
        EncodePageToken(kQuery, {.last_id = page.back().id}));
  }
  return grpc::Status::OK;
}

grpc::Status EvoService::RotateJoinCode(
    grpc::ServerContext* context, const v1::RotateJoinCodeRequest* request,
    v1::Session* response) {
  EVO_AUTHENTICATE(caller, context);
  EVO_GRPC_ASSIGN_OR_RETURN(storage::SessionRecord session,
                            OwnedSession(store_, caller, request->session(),
                                         "rotate the join code of"));
  EVO_GRPC_ASSIGN_OR_RETURN(std::string code, NewJoinCode());
  EVO_GRPC_ASSIGN_OR_RETURN(storage::SessionRecord rotated,
                            store_->SetSessionJoinCode(session.id, code));
  return ToGrpc(FillSession(store_, caller, rotated, response));
}

grpc::Status EvoService::LeaveSession(grpc::ServerContext* context,
                                      const v1::LeaveSessionRequest* request,
                                      v1::Session* response) {
  EVO_AUTHENTICATE(caller, context);
  const bool self = request->user().empty() || request->user() == caller.user;
  if (self && caller.user.empty()) {
    return ToGrpc(absl::InvalidArgumentError(
        "user is required without authentication (the anonymous user is in "
        "every session and cannot leave)"));
  }
  EVO_GRPC_ASSIGN_OR_RETURN(
      storage::SessionRecord session,
      self ? MemberSession(store_, caller, request->session())
           : OwnedSession(store_, caller, request->session(),
                          "remove "
                          "members from"));
  const std::string user = self ? caller.user : request->user();
  EVO_GRPC_ASSIGN_OR_RETURN(
      storage::SessionRecord updated,
      store_->RemoveSessionMember(session.id, user, caller.user));
  engine_->Touch(session.population_id);
  return ToGrpc(FillSession(store_, caller, updated, response));
}

grpc::Status EvoService::DeleteSession(
    grpc::ServerContext* context, const v1::DeleteSessionRequest* request,
    v1::DeleteSessionResponse* /*response*/) {
  EVO_AUTHENTICATE(caller, context);
  EVO_GRPC_ASSIGN_OR_RETURN(
      storage::SessionRecord session,
      OwnedSession(store_, caller, request->session(), "delete"));
  EVO_GRPC_RETURN_IF_ERROR(store_->DeleteSession(session.id));
  engine_->Touch(session.population_id);
  return grpc::Status::OK;
}

grpc::Status EvoService::WatchSession(
    grpc::ServerContext* context, const v1::WatchSessionRequest* request,
    grpc::ServerWriter<v1::SessionEvent>* writer) {
  EVO_AUTHENTICATE(caller, context);
  EVO_GRPC_ASSIGN_OR_RETURN(storage::SessionRecord session,
                            MemberSession(store_, caller, request->session()));
  if (request->after_event() < 0) {
    return ToGrpc(absl::InvalidArgumentError(absl::StrCat(
        "after_event is ", request->after_event(), "; it must be >= 0")));
  }
  const int64_t population_id = session.population_id;
  uint64_t version = engine_->Version(population_id);
  StreamRecheck recheck =
      Recheck(context, [this, name = request->session()](const Caller& again) {
        return MemberSession(store_, again, name).status();
      });
  EVO_GRPC_ASSIGN_OR_RETURN(
      int64_t last, SendSessionSnapshot(caller, session, &recheck, writer));
  SessionWatch watch;
  watch.session_id = session.id;
  watch.population_id = population_id;
  watch.recheck = &recheck;
  watch.cursor = request->after_event() > 0
                     ? std::min(request->after_event(), last)
                     : last;
  for (;;) {
    // Checked before the events are read, so that a member who was removed
    // still gets the LEFT event (and OK, as after leaving) and a deleted
    // session is reported as such.
    const absl::Status allowed = recheck.Due();
    EVO_GRPC_ASSIGN_OR_RETURN(bool open,
                              SendSessionEvents(caller, &watch, writer));
    if (!open) return grpc::Status::OK;
    if (!allowed.ok()) return ToGrpc(allowed);
    const absl::Duration wait = SendSessionProgress(&watch, writer);
    if (wait < absl::ZeroDuration()) return grpc::Status::CANCELLED;
    engine_->WaitForChange(population_id, version,
                           std::min(wait, recheck.UntilDue()));
    version = engine_->Version(population_id);
    if (context->IsCancelled()) return grpc::Status::CANCELLED;
    if (engine_->stopping()) {
      return grpc::Status(grpc::StatusCode::UNAVAILABLE,
                          "the server is shutting down; watch again (with "
                          "after_event) when it is back");
    }
  }
}

absl::StatusOr<int64_t> EvoService::SendSessionSnapshot(
    const Caller& caller, const storage::SessionRecord& session,
    StreamRecheck* recheck, grpc::ServerWriter<v1::SessionEvent>* writer) {
  absl::StatusOr<int64_t> last = store_->LastSessionEventId(session.id);
  if (!last.ok()) return last.status();
  v1::SessionEvent snapshot;
  snapshot.set_kind(v1::SNAPSHOT);
  snapshot.set_id(*last);
  *snapshot.mutable_time() = google::protobuf::util::TimeUtil::GetCurrentTime();
  absl::Status filled =
      FillSession(store_, caller, session, snapshot.mutable_session());
  if (!filled.ok()) return filled;
  snapshot.set_generation(snapshot.session().generation());
  if (!recheck->Write(writer, snapshot)) {
    return absl::CancelledError("cancelled");
  }
  return last;
}

absl::StatusOr<bool> EvoService::SendSessionEvents(
    const Caller& caller, SessionWatch* watch,
    grpc::ServerWriter<v1::SessionEvent>* writer) {
  for (;;) {
    absl::StatusOr<std::vector<storage::SessionEvent>> events =
        store_->ListSessionEvents(watch->session_id, watch->cursor,
                                  kEventsPerRead);
    if (absl::IsNotFound(events.status())) {
      return absl::AbortedError(
          absl::StrCat(SessionName(watch->session_id), " was deleted"));
    }
    if (!events.ok()) return events.status();
    for (const storage::SessionEvent& event : *events) {
      v1::SessionEvent proto;
      SessionEventToProto(event, &proto);
      if (!watch->recheck->Write(writer, proto)) {
        return absl::CancelledError("cancelled");
      }
      watch->cursor = event.id;
      if (event.kind == storage::SessionEventKind::kLeft &&
          !caller.user.empty() && event.subject == caller.user) {
        return false;
      }
    }
    if (events->size() < static_cast<size_t>(kEventsPerRead)) return true;
  }
}

absl::Duration EvoService::SendSessionProgress(
    SessionWatch* watch, grpc::ServerWriter<v1::SessionEvent>* writer) {
  const absl::Time now = absl::Now();
  const absl::Duration since = now - watch->last_progress_time;
  if (since < kMinProgressInterval) return kMinProgressInterval - since;
  absl::StatusOr<v1::EvolutionProgress> progress =
      Progress(watch->population_id);
  if (!progress.ok()) return kWatchPoll;  // the session's end is reported next
  std::string serialized = progress->SerializeAsString();
  if (serialized == watch->last_progress) return kWatchPoll;
  v1::SessionEvent event;
  event.set_kind(v1::PROGRESS);
  *event.mutable_time() = google::protobuf::util::TimeUtil::GetCurrentTime();
  event.set_generation(progress->generation());
  *event.mutable_progress() = *std::move(progress);
  if (!watch->recheck->Write(writer, event)) return -absl::Seconds(1);
  watch->last_progress = std::move(serialized);
  watch->last_progress_time = now;
  return kWatchPoll;
}

}  // namespace evo::service
