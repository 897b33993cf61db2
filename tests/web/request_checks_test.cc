// The HTTP gateway's other pure pieces: its header checks
// (server/web/request_checks.h), gzip encoding (gzip.h) and the embedded
// files (static_assets.h).
#include "server/web/request_checks.h"

#include <zlib.h>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/web/gzip.h"
#include "server/web/static_assets.h"

namespace evo::web {
namespace {

using ::testing::HasSubstr;

TEST(HostHeaderTest, HostWithoutPort) {
  EXPECT_EQ(HostOfHostHeader("localhost:8080"), "localhost");
  EXPECT_EQ(HostOfHostHeader("127.0.0.1"), "127.0.0.1");
  EXPECT_EQ(HostOfHostHeader("[::1]:80"), "[::1]");
  EXPECT_EQ(HostOfHostHeader("[::1]"), "[::1]");
  EXPECT_EQ(HostOfHostHeader("evil.example:1"), "evil.example");
}

TEST(HostHeaderTest, OnLoopbackOnlyLoopbackNamesPass) {
  for (const char* host : {"localhost", "localhost:9", "LOCALHOST:9",
                           "127.0.0.1:5", "127.1.2.3", "[::1]:8080"}) {
    EXPECT_TRUE(CheckHostHeader(host, true).ok()) << host;
  }
  for (const char* host :
       {"evil.example:8080", "", "10.0.0.1:80", "128.0.0.1", "[::2]:80",
        "127.0.0.1.evil.example", "localhost.evil.example", "0x7f000001",
        "localhost.", "[::ffff:127.0.0.1]"}) {
    const absl::Status status = CheckHostHeader(host, true);
    EXPECT_EQ(status.code(), absl::StatusCode::kPermissionDenied) << host;
    EXPECT_THAT(status.message(), HasSubstr("DNS rebinding")) << host;
  }
  EXPECT_TRUE(CheckHostHeader("evil.example:8080", false).ok());
  EXPECT_TRUE(CheckHostHeader("", false).ok());
}

TEST(SameOriginTest, OriginMustBeTheHostAndFetchSiteSameOrigin) {
  const char* host = "127.0.0.1:8080";
  EXPECT_TRUE(CheckSameOrigin("", "", host, "http").ok());
  EXPECT_TRUE(CheckSameOrigin("http://127.0.0.1:8080", "", host, "http").ok());
  EXPECT_TRUE(
      CheckSameOrigin("http://127.0.0.1:8080", "same-origin", host, "http")
          .ok());
  EXPECT_TRUE(CheckSameOrigin("", "none", host, "http").ok());
  EXPECT_TRUE(
      CheckSameOrigin("https://127.0.0.1:8080", "", host, "https").ok());
  struct Case {
    const char* origin;
    const char* site;
  };
  for (const Case& c : {Case{"http://evil.example", ""},
                        Case{"https://127.0.0.1:8080", ""},  // scheme
                        Case{"http://127.0.0.1:8081", ""},   // port
                        Case{"null", ""}, Case{"", "cross-site"},
                        Case{"", "same-site"},  // another port, same host
                        Case{"http://127.0.0.1:8080", "cross-site"}}) {
    const absl::Status status = CheckSameOrigin(c.origin, c.site, host, "http");
    EXPECT_EQ(status.code(), absl::StatusCode::kPermissionDenied)
        << c.origin << " " << c.site;
    EXPECT_EQ(status.message(), "cross-origin request refused");
  }
}

TEST(ContentTypeTest, OnlyApplicationJson) {
  EXPECT_TRUE(IsJsonContentType("application/json"));
  EXPECT_TRUE(IsJsonContentType("Application/JSON; charset=utf-8"));
  EXPECT_FALSE(IsJsonContentType(""));
  EXPECT_FALSE(IsJsonContentType("text/plain"));
  EXPECT_FALSE(IsJsonContentType("application/x-www-form-urlencoded"));
  EXPECT_FALSE(IsJsonContentType("application/jsonp"));
}

TEST(ContentTypeTest, PrintableAscii) {
  EXPECT_TRUE(IsPrintableAscii("Bearer evo_abc-DEF_123"));
  EXPECT_TRUE(IsPrintableAscii(""));
  EXPECT_FALSE(IsPrintableAscii("Bearer \x01"));
  EXPECT_FALSE(IsPrintableAscii("Bearer caf\xC3\xA9"));
}

TEST(GzipTest, AcceptEncoding) {
  EXPECT_TRUE(AcceptsGzip("gzip"));
  EXPECT_TRUE(AcceptsGzip("gzip, deflate, br"));
  EXPECT_TRUE(AcceptsGzip("br;q=1.0, GZIP;q=0.5"));
  EXPECT_TRUE(AcceptsGzip("*"));
  EXPECT_FALSE(AcceptsGzip(""));
  EXPECT_FALSE(AcceptsGzip("br"));
  EXPECT_FALSE(AcceptsGzip("gzip;q=0"));
  EXPECT_FALSE(AcceptsGzip("gzip;q=0.000, identity"));
  EXPECT_FALSE(AcceptsGzip("x-gzip-not"));
}

std::string Gunzip(const std::string& encoded) {
  z_stream stream{};
  EXPECT_EQ(inflateInit2(&stream, 15 + 16), Z_OK);
  std::string out(1 << 20, '\0');
  stream.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(encoded.data()));
  stream.avail_in = static_cast<uInt>(encoded.size());
  stream.next_out = reinterpret_cast<Bytef*>(out.data());
  stream.avail_out = static_cast<uInt>(out.size());
  EXPECT_EQ(inflate(&stream, Z_FINISH), Z_STREAM_END);
  out.resize(stream.total_out);
  inflateEnd(&stream);
  return out;
}

TEST(GzipTest, RoundTripsAndCaches) {
  std::string text;
  for (int i = 0; i < 1000; ++i) text += "walker " + std::to_string(i) + "\n";
  const std::string encoded = Gzip(text, 6);
  EXPECT_LT(encoded.size(), text.size() / 2);
  EXPECT_EQ(Gunzip(encoded), text);
  GzipCache cache(2);
  const absl::string_view first = cache.Get(1, text);
  EXPECT_EQ(Gunzip(std::string(first)), text);
  EXPECT_EQ(cache.Get(1, text).data(), first.data());  // made once
}

// A stream's pieces decode, as they arrive, to everything written so far;
// Finish ends the member so the whole decodes as one gzip file.
TEST(GzipTest, StreamFlushesEveryPiece) {
  GzipStream gzip(6);
  ASSERT_TRUE(gzip.ok());
  std::string sent, plain;
  for (int i = 0; i < 50; ++i) {
    const std::string line = "{\"result\":{\"frame\":" + std::to_string(i) + "}}\n";
    plain += line;
    sent += gzip.Write(line);
    z_stream stream{};
    ASSERT_EQ(inflateInit2(&stream, 15 + 16), Z_OK);
    std::string out(1 << 16, '\0');
    stream.next_in = reinterpret_cast<Bytef*>(sent.data());
    stream.avail_in = static_cast<uInt>(sent.size());
    stream.next_out = reinterpret_cast<Bytef*>(out.data());
    stream.avail_out = static_cast<uInt>(out.size());
    const int result = inflate(&stream, Z_SYNC_FLUSH);
    EXPECT_TRUE(result == Z_OK || result == Z_BUF_ERROR) << result;
    out.resize(stream.total_out);
    inflateEnd(&stream);
    ASSERT_EQ(out, plain) << "after line " << i;
  }
  sent += gzip.Finish();
  EXPECT_EQ(Gunzip(sent), plain);
  EXPECT_LT(sent.size(), plain.size());
}

TEST(StaticAssetsTest, ThePageAndTheVendorFilesAreEmbedded) {
  const StaticAsset* index = FindStaticAsset("index.html");
  ASSERT_NE(index, nullptr);
  EXPECT_EQ(index->content_type, "text/html; charset=utf-8");
  EXPECT_THAT(std::string(index->data), HasSubstr("<html"));
  const struct {
    const char* path;
    const char* type;
    size_t at_least;
  } vendor[] = {
      {"vendor/three.module.js", "text/javascript", 100000},
      {"vendor/three.core.js", "text/javascript", 1000000},
      {"vendor/three-LICENSE.txt", "text/plain; charset=utf-8", 500},
      {"vendor/uPlot.esm.js", "text/javascript", 50000},
      {"vendor/uPlot.min.css", "text/css", 500},
      {"vendor/uPlot-LICENSE.txt", "text/plain; charset=utf-8", 500},
  };
  for (const auto& v : vendor) {
    const StaticAsset* asset = FindStaticAsset(v.path);
    ASSERT_NE(asset, nullptr) << v.path;
    EXPECT_EQ(asset->content_type, v.type) << v.path;
    EXPECT_GE(asset->data.size(), v.at_least) << v.path;
    EXPECT_TRUE(asset->compressible) << v.path;
  }
  EXPECT_THAT(std::string(FindStaticAsset("vendor/three-LICENSE.txt")->data),
              HasSubstr("MIT"));
  EXPECT_EQ(FindStaticAsset("nope.js"), nullptr);
  EXPECT_EQ(FindStaticAsset("../index.html"), nullptr);
  EXPECT_EQ(FindStaticAsset(""), nullptr);
}

TEST(StaticAssetsTest, ContentTypesByExtension) {
  EXPECT_EQ(ContentTypeFor("a.svg"), "image/svg+xml");
  EXPECT_EQ(ContentTypeFor("a.png"), "image/png");
  EXPECT_EQ(ContentTypeFor("a.json"), "application/json");
  EXPECT_EQ(ContentTypeFor("A.JS"), "text/javascript");
  EXPECT_EQ(ContentTypeFor("a.wasm"), "application/octet-stream");
}

}  // namespace
}  // namespace evo::web
