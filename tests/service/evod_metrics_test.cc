// evod --metrics against a real evod: the Prometheus endpoint read over HTTP
// (cpp-httplib's client) while an evolution runs, and the flag's errors.
#include <grpcpp/grpcpp.h>

#include <future>
#include <map>
#include <string>
#include <thread>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "absl/time/clock.h"
#include "gmock/gmock.h"
#include "httplib.h"
#include "tests/service/metrics_scrape.h"
#include "tests/service/test_fixture.h"

namespace evo::testing {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

class EvodMetricsTest : public EvodTest {
 protected:
  void StartWithMetrics() {
    absl::StatusOr<EvodProcess> server =
        EvodProcess::Start(db_, 2, {"--metrics", "127.0.0.1:0"});
    ASSERT_TRUE(server.ok()) << server.status();
    server_ = std::make_unique<EvodProcess>(*std::move(server));
    client_ = Connect(server_->address());
    host_port_ = MetricsHostPort(server_->metrics_url());
  }

  Samples Scrape(std::string* text = nullptr) {
    return testing::Scrape(host_port_, text);
  }

  std::string host_port_;
};

TEST_F(EvodMetricsTest, TheEndpointFollowsAnEvolutionAsItRuns) {
  StartWithMetrics();
  const Samples idle = Scrape();
  EXPECT_EQ(Get(idle, "evod_workers"), 2);
  EXPECT_EQ(Get(idle, "evod_queue_depth"), 0);
  EXPECT_GT(Get(idle, "evod_database_bytes"), 0);
  EXPECT_EQ(idle.count("evod_evaluations_total{species=\"walker2d\"}"), 0u);

  const v1::Population p = CreatePopulation(client_.get(), "walker2d", 200, 3);
  // Scrapes while 30 generations of 200 are bred and evaluated.
  v1::EvolveRequest evolve;
  evolve.set_population(p.name());
  evolve.set_generations(30);
  std::future<absl::Status> run = std::async(std::launch::async, [&] {
    return client_->Evolve(evolve, [](const auto&) { return true; });
  });
  double most_queued = 0, last_evaluated = 0;
  bool grew = false;
  for (int i = 0; i < 200 && run.wait_for(std::chrono::milliseconds(0)) !=
                                 std::future_status::ready;
       ++i) {
    const Samples during = Scrape();
    most_queued = std::max(most_queued, Get(during, "evod_queue_depth"));
    auto evaluated = during.find("evod_evaluations_total{species=\"walker2d\"}");
    if (evaluated != during.end()) {
      grew = grew || (last_evaluated > 0 && evaluated->second > last_evaluated);
      EXPECT_GE(evaluated->second, last_evaluated);  // a counter
      last_evaluated = evaluated->second;
    }
    absl::SleepFor(absl::Milliseconds(20));
  }
  ASSERT_TRUE(run.get().ok());
  EXPECT_GT(most_queued, 0);
  EXPECT_TRUE(grew) << "no scrape saw the evaluations go up";

  std::string text;
  const Samples after = Scrape(&text);
  EXPECT_EQ(Get(after, "evod_evaluations_total{species=\"walker2d\"}"),
            200.0 * 31);
  EXPECT_EQ(Get(after, "evod_queue_depth"), 0);
  EXPECT_EQ(Get(after, "evod_rpc_requests_total{code=\"OK\",method=\"/evo.v1."
                     "Evo/CreatePopulation\"}"),
            1);
  EXPECT_EQ(Get(after, "evod_rpc_requests_total{code=\"OK\",method=\"/evo.v1."
                     "Evo/Evolve\"}"),
            1);
  EXPECT_EQ(Get(after, "evod_rpc_duration_seconds_count{method=\"/evo.v1.Evo/"
                     "Evolve\"}"),
            1);
  // Every write transaction is in the histogram, and the WAL has frames.
  const double transactions = Get(after, "evod_store_transactions_total");
  EXPECT_GT(transactions, 31);
  EXPECT_EQ(Get(after, "evod_store_transaction_seconds_count"), transactions);
  EXPECT_EQ(Get(after, "evod_store_transaction_seconds_bucket{le=\"+Inf\"}"),
            transactions);
  EXPECT_GT(Get(after, "evod_store_transaction_seconds_sum"), 0);
  EXPECT_GT(Get(after, "evod_store_wal_frames"), 0);
  EXPECT_THAT(text, HasSubstr("# TYPE evod_store_transaction_seconds histogram"));
  EXPECT_THAT(text, HasSubstr("# TYPE evod_evaluations_total counter"));
}

// Failed calls are counted by code; a made-up method name is "unknown", so a
// client cannot grow the label set.
TEST_F(EvodMetricsTest, CodesAndUnknownMethodsAreCountedWithinBoundLabels) {
  StartWithMetrics();
  v1::GetGenomeRequest missing;
  missing.set_name("genomes/999");
  EXPECT_EQ(client_->GetGenome(missing).status().code(),
            absl::StatusCode::kNotFound);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(RawUnary("NoSuchMethod" + std::to_string(i), "").error_code(),
              grpc::StatusCode::UNIMPLEMENTED);
  }
  std::string text;
  const Samples samples = Scrape(&text);
  EXPECT_EQ(Get(samples, "evod_rpc_requests_total{code=\"NOT_FOUND\",method=\"/"
                       "evo.v1.Evo/GetGenome\"}"),
            1);
  EXPECT_THAT(text, Not(HasSubstr("NoSuchMethod")));
  EXPECT_EQ(Get(samples, "evod_rpc_requests_total{code=\"UNIMPLEMENTED\","
                         "method=\"unknown\"}"),
            3);
}

TEST(EvodMetricsFlagTest, ABadAddressIsRefusedNamingTheFlag) {
  for (const char* bad : {"nope", "127.0.0.1:99999", ":80"}) {
    const CommandResult result =
        RunCommand({EvodPath(), "--db", ::testing::TempDir() + "metrics.db",
                    "--listen", "127.0.0.1:0", "--insecure-no-auth",
                    "--metrics", bad});
    EXPECT_NE(result.exit_code, 0) << bad;
    EXPECT_THAT(result.err, HasSubstr("--metrics")) << bad;
  }
}

}  // namespace
}  // namespace evo::testing
