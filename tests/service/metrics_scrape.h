// Reading evod's Prometheus endpoint (--metrics) in the integration tests,
// with cpp-httplib's client: a real HTTP GET of the text format.
#ifndef EVO_TESTS_SERVICE_METRICS_SCRAPE_H_
#define EVO_TESTS_SERVICE_METRICS_SCRAPE_H_

#include <map>
#include <string>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "httplib.h"

namespace evo::testing {

// A scrape: each sample line's value by its name and labels as written
// ("evod_rpc_requests_total{code=\"OK\",method=\"/evo.v1.Evo/Evolve\"}").
using Samples = std::map<std::string, double>;

// The sample `key`; a missing one fails the test (and reads as -1).
inline double Get(const Samples& samples, const std::string& key) {
  auto found = samples.find(key);
  if (found == samples.end()) {
    ADD_FAILURE() << "no sample " << key;
    return -1;
  }
  return found->second;
}

// The sample `key`, or 0 when there is none (a counter not yet counted).
inline double GetOrZero(const Samples& samples, const std::string& key) {
  auto found = samples.find(key);
  return found == samples.end() ? 0 : found->second;
}

// "127.0.0.1:PORT" of evod's "evod metrics on http://127.0.0.1:PORT/metrics";
// fails the test for any other form.
inline std::string MetricsHostPort(const std::string& url) {
  EXPECT_TRUE(absl::StartsWith(url, "http://127.0.0.1:")) << url;
  EXPECT_TRUE(absl::EndsWith(url, "/metrics")) << url;
  return std::string(
      absl::StripSuffix(absl::StripPrefix(url, "http://"), "/metrics"));
}

// GET http://host_port/metrics, parsed; the body in *text when given.
inline Samples Scrape(const std::string& host_port,
                      std::string* text = nullptr) {
  const size_t colon = host_port.rfind(':');
  int port = 0;
  EXPECT_TRUE(absl::SimpleAtoi(host_port.substr(colon + 1), &port));
  httplib::Client http(host_port.substr(0, colon), port);
  http.set_read_timeout(10, 0);
  httplib::Result got = http.Get("/metrics");
  Samples samples;
  EXPECT_TRUE(got);
  if (!got) return samples;
  EXPECT_EQ(got->status, 200);
  EXPECT_THAT(got->get_header_value("Content-Type"),
              ::testing::HasSubstr("text/plain"));
  if (text != nullptr) *text = got->body;
  for (absl::string_view line : absl::StrSplit(got->body, '\n')) {
    if (line.empty() || line[0] == '#') continue;
    const size_t space = line.rfind(' ');
    double value = 0;
    if (space == absl::string_view::npos ||
        !absl::SimpleAtod(line.substr(space + 1), &value)) {
      ADD_FAILURE() << "not a sample: " << line;
      continue;
    }
    samples[std::string(line.substr(0, space))] = value;
  }
  return samples;
}

}  // namespace evo::testing

#endif  // EVO_TESTS_SERVICE_METRICS_SCRAPE_H_
