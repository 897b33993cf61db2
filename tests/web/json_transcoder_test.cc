// The HTTP gateway's pure transcoding (server/web/json_transcoder.h): methods
// found by name in the descriptors, JSON to binary requests and binary
// responses to JSON, and gRPC statuses to HTTP statuses and error JSON.
#include "server/web/json_transcoder.h"

#include "absl/strings/str_cat.h"
#include "evo/v1/evo.pb.h"
#include "gmock/gmock.h"
#include "google/protobuf/util/json_util.h"
#include "gtest/gtest.h"

namespace evo::web {
namespace {

using ::testing::HasSubstr;

Method MustFind(absl::string_view name) {
  absl::StatusOr<Method> method = FindMethod(name);
  EXPECT_TRUE(method.ok()) << method.status();
  return method.ok() ? *method : Method();
}

TEST(FindMethodTest, FindsEveryShapeByName) {
  const Method get = MustFind("GetPopulation");
  EXPECT_EQ(get.path, "/evo.v1.Evo/GetPopulation");
  EXPECT_EQ(get.shape, CallShape::kUnary);
  EXPECT_EQ(get.descriptor->input_type()->full_name(),
            "evo.v1.GetPopulationRequest");
  for (const char* name :
       {"Evolve", "WatchEvolution", "GetTrace", "WatchSession"}) {
    EXPECT_EQ(MustFind(name).shape, CallShape::kServerStreaming) << name;
  }
  EXPECT_EQ(MustFind("BatchEvaluate").shape, CallShape::kClientStreaming);
}

TEST(FindMethodTest, AnUnknownNameIsNotFoundAndNamed) {
  for (const char* name : {"Nope", "getPopulation", "", "evo.v1.Evo"}) {
    absl::StatusOr<Method> method = FindMethod(name);
    ASSERT_FALSE(method.ok()) << name;
    EXPECT_EQ(method.status().code(), absl::StatusCode::kNotFound);
    EXPECT_THAT(method.status().message(),
                HasSubstr(absl::StrCat("\"", name, "\"")));
  }
}

TEST(JsonToRequestTest, ParsesTheJsonMappingInBothNameStyles) {
  const Method create = MustFind("CreatePopulation");
  for (const char* json :
       {R"({"species":"walker2d","size":4,"seed":"7","displayName":"w"})",
        R"({"species":"walker2d","size":4,"seed":7,"display_name":"w"})"}) {
    absl::StatusOr<std::string> binary = JsonToRequest(create, json);
    ASSERT_TRUE(binary.ok()) << binary.status();
    v1::CreatePopulationRequest request;
    ASSERT_TRUE(request.ParseFromString(*binary));
    EXPECT_EQ(request.species(), "walker2d");
    EXPECT_EQ(request.size(), 4);
    EXPECT_EQ(request.seed(), 7u);
    EXPECT_EQ(request.display_name(), "w");
  }
}

TEST(JsonToRequestTest, AnEmptyBodyIsTheDefaultRequest) {
  for (const char* json : {"", "  \n", "{}"}) {
    absl::StatusOr<std::string> binary =
        JsonToRequest(MustFind("GetServerStatus"), json);
    ASSERT_TRUE(binary.ok()) << binary.status();
    EXPECT_EQ(*binary, "");
  }
}

TEST(JsonToRequestTest, AnUnknownFieldIsInvalidAndNamed) {
  absl::StatusOr<std::string> binary = JsonToRequest(
      MustFind("GetPopulation"), R"({"name":"populations/1","bogusField":1})");
  ASSERT_FALSE(binary.ok());
  EXPECT_EQ(binary.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(binary.status().message(), HasSubstr("bogusField"));
  EXPECT_THAT(binary.status().message(),
              HasSubstr("evo.v1.GetPopulationRequest"));
}

TEST(JsonToRequestTest, MalformedJsonAndWrongTypesAreInvalid) {
  const Method create = MustFind("CreatePopulation");
  for (const char* json : {"{", "[]", R"({"size":"many"})", "null",
                           R"({"species":5})", R"({"size":1.5})"}) {
    absl::StatusOr<std::string> binary = JsonToRequest(create, json);
    ASSERT_FALSE(binary.ok()) << json;
    EXPECT_EQ(binary.status().code(), absl::StatusCode::kInvalidArgument)
        << json;
  }
}

TEST(ResponseToJsonTest, PrintsCamelCaseWithZerosAndInt64AsStrings) {
  v1::Population population;
  population.set_name("populations/3");
  population.set_display_name("walkers");
  population.set_generation(12);
  absl::StatusOr<std::string> json =
      ResponseToJson(MustFind("GetPopulation"), population.SerializeAsString());
  ASSERT_TRUE(json.ok()) << json.status();
  EXPECT_THAT(*json, HasSubstr(R"("name":"populations/3")"));
  EXPECT_THAT(*json, HasSubstr(R"("displayName":"walkers")"));
  EXPECT_THAT(*json, HasSubstr(R"("generation":"12")"));
  EXPECT_THAT(*json, HasSubstr(R"("size":0)"));                // a zero
  EXPECT_THAT(*json, HasSubstr(R"("targetGeneration":"0")"));  // int64 zero
}

TEST(ResponseToJsonTest, RoundTripsThroughTheRequestParser) {
  // A message that is both a response and (as JSON) parseable again.
  v1::Population population;
  population.set_name("populations/3");
  population.set_size(60);
  population.set_seed(18446744073709551615u);
  absl::StatusOr<std::string> json = ResponseToJson(
      MustFind("CreatePopulation"), population.SerializeAsString());
  ASSERT_TRUE(json.ok()) << json.status();
  EXPECT_THAT(*json, HasSubstr(R"("seed":"18446744073709551615")"));
  v1::Population parsed;
  ASSERT_TRUE(google::protobuf::util::JsonStringToMessage(*json, &parsed).ok());
  EXPECT_EQ(parsed.SerializeAsString(), population.SerializeAsString());
}

TEST(ResponseToJsonTest, BytesThatDoNotParseAreInternal) {
  absl::StatusOr<std::string> json =
      ResponseToJson(MustFind("GetPopulation"), "\xff\xff\xff");
  ASSERT_FALSE(json.ok());
  EXPECT_EQ(json.status().code(), absl::StatusCode::kInternal);
}

TEST(HttpStatusForTest, MapsAsGrpcGatewayDoes) {
  using C = absl::StatusCode;
  const std::pair<C, int> expected[] = {
      {C::kOk, 200},
      {C::kCancelled, 499},
      {C::kUnknown, 500},
      {C::kInvalidArgument, 400},
      {C::kDeadlineExceeded, 504},
      {C::kNotFound, 404},
      {C::kAlreadyExists, 409},
      {C::kPermissionDenied, 403},
      {C::kResourceExhausted, 429},
      {C::kFailedPrecondition, 400},
      {C::kAborted, 409},
      {C::kOutOfRange, 400},
      {C::kUnimplemented, 501},
      {C::kInternal, 500},
      {C::kUnavailable, 503},
      {C::kDataLoss, 500},
      {C::kUnauthenticated, 401},
  };
  for (const auto& [code, http] : expected) {
    EXPECT_EQ(HttpStatusFor(code), http) << absl::StatusCodeToString(code);
  }
  EXPECT_EQ(HttpStatusFor(static_cast<C>(99)), 500);
}

TEST(ErrorJsonTest, CodeNameAndMessageVerbatim) {
  EXPECT_EQ(ErrorJson(absl::NotFoundError("population 7 does not exist")),
            R"({"code":5,"status":"NOT_FOUND",)"
            R"("message":"population 7 does not exist"})");
  EXPECT_EQ(ErrorJson(absl::UnauthenticatedError("")),
            R"({"code":16,"status":"UNAUTHENTICATED","message":""})");
}

TEST(ErrorJsonTest, EscapesAndRepairsTheMessage) {
  EXPECT_EQ(JsonQuote("a \"b\" \\ c\nd\te\x01"),
            R"("a \"b\" \\ c\nd\u0009e\u0001")");
  EXPECT_EQ(JsonQuote("caf\xC3\xA9 \xF0\x9F\x9A\xB6"),
            "\"caf\xC3\xA9 \xF0\x9F\x9A\xB6\"");  // UTF-8 kept
  // A stray byte, a cut sequence, an overlong form, a surrogate: U+FFFD.
  EXPECT_EQ(JsonQuote("x\xFFy"), "\"x\xEF\xBF\xBDy\"");
  EXPECT_EQ(JsonQuote("x\xC3"), "\"x\xEF\xBF\xBD\"");
  EXPECT_EQ(JsonQuote("\xC0\xAF"), "\"\xEF\xBF\xBD\xEF\xBF\xBD\"");
  EXPECT_EQ(JsonQuote("\xED\xA0\x80"),
            "\"\xEF\xBF\xBD\xEF\xBF\xBD\xEF\xBF\xBD\"");
}

TEST(StreamLinesTest, ResultAndErrorLines) {
  EXPECT_EQ(ResultLine(R"({"a":1})"), "{\"result\":{\"a\":1}}\n");
  EXPECT_EQ(ErrorLine(absl::AbortedError("session 3 was deleted")),
            "{\"error\":{\"code\":10,\"status\":\"ABORTED\","
            "\"message\":\"session 3 was deleted\"}}\n");
}

}  // namespace
}  // namespace evo::web
