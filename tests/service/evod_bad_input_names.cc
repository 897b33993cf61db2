// evod_bad_input_test's resource-name cases: every RPC that takes a
// population, genome, session or gallery name, with every kind of bad name
// (empty, zero, negative, beyond int64, malformed, SQL, NUL bytes, a name of
// another collection) and an unknown id.
#include "absl/strings/escaping.h"
#include "tests/service/evod_bad_input_test.h"

namespace evo::testing::bad_input {
namespace {

// Every kind of bad resource name for one field of one RPC.
void AddNameCases(const NameTarget& t, std::vector<BadCase>* cases) {
  const std::string& c = t.collection;
  const std::string quoted = t.field + " \"";
  const std::vector<std::string> malformed = {
      "0",
      "-1",
      c + "/0",
      c + "/-7",
      c + "/9223372036854775807",  // INT64_MAX: more digits than any id
      c + "/9223372036854775808",  // beyond int64
      c + "/99999999999999999999999999999999",
      c + "/1/",
      c + "//1",
      " 1",
      "1 ",
      "+1",
      "0x1f",
      "1e3",
      c + "/" + kSql,
      std::string("1\0", 2),
      c + "/\"1\"",
      std::string(10000, '7'),
      t.foreign,  // a name of another collection
      "sessions/x",
  };
  if (t.required) {
    cases->push_back({t.rpc + " " + t.field + " empty",
                      [t] { return t.call(""); }, Code::kInvalidArgument,
                      t.field + " is required"});
  }
  for (const std::string& name : malformed) {
    cases->push_back({absl::StrCat(t.rpc, " ", t.field, " ",
                                   absl::CHexEscape(name.substr(0, 40))),
                      [t, name] { return t.call(name); },
                      Code::kInvalidArgument, quoted});
  }
  if (t.missing.empty()) return;
  for (const std::string& name : {c + "/999999", std::string("999999")}) {
    cases->push_back({t.rpc + " " + t.field + " missing " + name,
                      [t, name] { return t.call(name); }, Code::kNotFound,
                      t.missing});
  }
}

// A unary call of `method` with `base`, its name field (`field`) set to the
// name given: the status.
template <typename Request, typename Response>
std::function<absl::Status(const std::string&)> WithName(
    client::EvoClient* c,
    absl::StatusOr<Response> (client::EvoClient::*method)(
        const Request&, const client::CallOptions&),
    std::string* (Request::*field)(), Request base = {}) {
  return [=](const std::string& name) {
    Request request = base;
    *(request.*field)() = name;
    return (c->*method)(request, {}).status();
  };
}

}  // namespace

std::vector<NameTarget> EvodBadInputTest::PopulationTargets() {
  using client::EvoClient;
  auto target = [this](std::string rpc, std::string field,
                       std::function<absl::Status(const std::string&)> call) {
    return NameTarget{
        rpc, field, "populations", walker_, "population 999999 does not exist",
        call};
  };
  EvoClient* c = client_.get();
  v1::SubmitGenomesRequest submit;
  AddGenome(Genes(17), &submit);
  return {
      target("GetPopulation", "name",
             WithName(c, &EvoClient::GetPopulation,
                      &v1::GetPopulationRequest::mutable_name)),
      target("DeletePopulation", "name",
             WithName(c, &EvoClient::DeletePopulation,
                      &v1::DeletePopulationRequest::mutable_name)),
      target("SubmitGenomes", "population",
             WithName(c, &EvoClient::SubmitGenomes,
                      &v1::SubmitGenomesRequest::mutable_population, submit)),
      target("ListGenomes", "population",
             WithName(c, &EvoClient::ListGenomes,
                      &v1::ListGenomesRequest::mutable_population)),
      target("StreamGenomes", "population",
             [c](const std::string& n) {
               v1::ListGenomesRequest r;
               r.set_population(n);
               return c->StreamGenomes(r, Ignore<v1::ListGenomesResponse>());
             }),
      target("ListGenerationStats", "population",
             WithName(c, &EvoClient::ListGenerationStats,
                      &v1::ListGenerationStatsRequest::mutable_population)),
      target("Evolve", "population",
             [c](const std::string& n) {
               v1::EvolveRequest r;
               r.set_population(n);
               r.set_generations(1);
               return c->Evolve(r, Ignore<v1::EvolutionProgress>());
             }),
      target("WatchEvolution", "population",
             [c](const std::string& n) {
               v1::WatchEvolutionRequest r;
               r.set_population(n);
               return c->WatchEvolution(r, Ignore<v1::EvolutionProgress>());
             }),
      target("CancelEvolution", "population",
             WithName(c, &EvoClient::CancelEvolution,
                      &v1::CancelEvolutionRequest::mutable_population)),
      target("CreateSession", "population",
             WithName(c, &EvoClient::CreateSession,
                      &v1::CreateSessionRequest::mutable_population)),
  };
}

std::vector<NameTarget> EvodBadInputTest::GenomeTargets() {
  using client::EvoClient;
  auto target = [this](std::string rpc, std::string field,
                       std::function<absl::Status(const std::string&)> call) {
    return NameTarget{
        rpc, field, "genomes", walkers_, "genome 999999 does not exist", call};
  };
  EvoClient* c = client_.get();
  v1::VoteRequest vote;
  vote.set_session(session_);
  vote.set_value(1);
  v1::PickRequest pick;
  pick.set_session(session_);
  v1::ListGenomesRequest list;
  list.set_population(walkers_);
  std::vector<NameTarget> targets = {
      target("GetGenome", "name",
             WithName(c, &EvoClient::GetGenome,
                      &v1::GetGenomeRequest::mutable_name)),
      target("GetLineage", "genome",
             WithName(c, &EvoClient::GetLineage,
                      &v1::GetLineageRequest::mutable_genome)),
      target(
          "Mutate", "parent",
          WithName(c, &EvoClient::Mutate, &v1::MutateRequest::mutable_parent)),
      target("Crossover", "parents[1]",
             [this](const std::string& n) {
               v1::CrossoverRequest r;
               r.add_parents(walker_);
               r.add_parents(n);
               return client_->Crossover(r).status();
             }),
      target("GetTrace", "genome",
             [c](const std::string& n) {
               v1::GetTraceRequest r;
               r.set_genome(n);
               return c->GetTrace(r, Ignore<v1::TraceChunk>());
             }),
      target("Vote", "genome",
             WithName(c, &EvoClient::Vote, &v1::VoteRequest::mutable_genome,
                      vote)),
      target("Pick", "genome",
             WithName(c, &EvoClient::Pick, &v1::PickRequest::mutable_genome,
                      pick)),
  };
  // `after` is an optional lower bound, not a reference: "" and a missing id
  // are fine there.
  targets.push_back({"ListGenomes", "after", "genomes", walkers_, "",
                     WithName(c, &EvoClient::ListGenomes,
                              &v1::ListGenomesRequest::mutable_after, list),
                     /*required=*/false});
  targets.push_back({"StreamGenomes", "after", "genomes", walkers_, "",
                     [c, list](const std::string& n) {
                       v1::ListGenomesRequest r = list;
                       r.set_after(n);
                       return c->StreamGenomes(
                           r, Ignore<v1::ListGenomesResponse>());
                     },
                     /*required=*/false});
  return targets;
}

std::vector<NameTarget> EvodBadInputTest::SessionTargets() {
  using client::EvoClient;
  auto target = [this](std::string rpc,
                       std::function<absl::Status(const std::string&)> call) {
    return NameTarget{
        rpc, "session", "sessions", walkers_, "session 999999 does not exist",
        call};
  };
  EvoClient* c = client_.get();
  v1::InviteToSessionRequest invite;
  invite.set_user("bob");
  v1::VoteRequest vote;
  vote.set_genome(walker_);
  vote.set_value(1);
  v1::PickRequest pick;
  pick.set_genome(walker_);
  return {
      target("GetSession", WithName(c, &EvoClient::GetSession,
                                    &v1::GetSessionRequest::mutable_session)),
      target("InviteToSession",
             WithName(c, &EvoClient::InviteToSession,
                      &v1::InviteToSessionRequest::mutable_session, invite)),
      target("ListBrood", WithName(c, &EvoClient::ListBrood,
                                   &v1::ListBroodRequest::mutable_session)),
      target("Vote", WithName(c, &EvoClient::Vote,
                              &v1::VoteRequest::mutable_session, vote)),
      target("Pick", WithName(c, &EvoClient::Pick,
                              &v1::PickRequest::mutable_session, pick)),
      target("Advance", WithName(c, &EvoClient::Advance,
                                 &v1::AdvanceRequest::mutable_session)),
  };
}

// The RPCs added with sharing and the gallery, through the generated stub.
std::vector<NameTarget> EvodBadInputTest::NewerTargets() {
  using S = v1::Evo::Stub;
  v1::PublishRequest publish;
  publish.set_title("best");
  v1::LeaveSessionRequest leave;  // without authentication a user is needed
  leave.set_user("bob");
  auto population = [&](auto call) {
    return NameTarget{"UpdatePopulation",
                      "population",
                      "populations",
                      walker_,
                      "population 999999 does not exist",
                      call};
  };
  auto entry = [&](std::string rpc, auto call) {
    return NameTarget{
        rpc, "entry", "gallery", walker_, "gallery entry 999999 does not exist",
        call};
  };
  auto session = [&](std::string rpc, auto call) {
    return NameTarget{
        rpc, "session", "sessions", walkers_, "session 999999 does not exist",
        call};
  };
  return {
      population(
          StubWithName(&S::UpdatePopulation,
                       &v1::UpdatePopulationRequest::mutable_population)),
      {"Publish", "genome", "genomes", walkers_, "genome 999999 does not exist",
       StubWithName(&S::Publish, &v1::PublishRequest::mutable_genome, publish)},
      entry("GetGalleryEntry",
            StubWithName(&S::GetGalleryEntry,
                         &v1::GetGalleryEntryRequest::mutable_entry)),
      entry("Unpublish",
            StubWithName(&S::Unpublish, &v1::UnpublishRequest::mutable_entry)),
      session("LeaveSession",
              StubWithName(&S::LeaveSession,
                           &v1::LeaveSessionRequest::mutable_session, leave)),
      session("DeleteSession",
              StubWithName(&S::DeleteSession,
                           &v1::DeleteSessionRequest::mutable_session)),
      session("RotateJoinCode",
              StubWithName(&S::RotateJoinCode,
                           &v1::RotateJoinCodeRequest::mutable_session)),
  };
}

std::vector<BadCase> EvodBadInputTest::NameCases() {
  std::vector<BadCase> cases;
  for (const auto& targets : {PopulationTargets(), GenomeTargets(),
                              SessionTargets(), NewerTargets()}) {
    for (const NameTarget& t : targets) AddNameCases(t, &cases);
  }
  return cases;
}

}  // namespace evo::testing::bad_input
