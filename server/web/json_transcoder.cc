#include "server/web/json_transcoder.h"

#include <cstdint>
#include <memory>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "google/protobuf/message.h"
#include "google/protobuf/util/json_util.h"

namespace evo::web {
namespace {

namespace pb = ::google::protobuf;

// A fresh message of `type` from the generated factory.
std::unique_ptr<pb::Message> NewMessage(const pb::Descriptor* type) {
  return std::unique_ptr<pb::Message>(
      pb::MessageFactory::generated_factory()->GetPrototype(type)->New());
}

// The length of the well-formed UTF-8 sequence at text[i], or 0 if there is
// none (a stray continuation byte, an overlong form, a surrogate, beyond
// U+10FFFF, or cut short).
size_t Utf8SequenceLength(absl::string_view text, size_t i) {
  const auto byte = [&](size_t k) {
    return static_cast<unsigned char>(text[k]);
  };
  const unsigned char lead = byte(i);
  size_t length;
  uint32_t code_point, minimum;
  if (lead < 0x80) return 1;
  if ((lead & 0xE0) == 0xC0) {
    length = 2, code_point = lead & 0x1F, minimum = 0x80;
  } else if ((lead & 0xF0) == 0xE0) {
    length = 3, code_point = lead & 0x0F, minimum = 0x800;
  } else if ((lead & 0xF8) == 0xF0) {
    length = 4, code_point = lead & 0x07, minimum = 0x10000;
  } else {
    return 0;
  }
  if (i + length > text.size()) return 0;
  for (size_t k = 1; k < length; ++k) {
    if ((byte(i + k) & 0xC0) != 0x80) return 0;
    code_point = (code_point << 6) | (byte(i + k) & 0x3F);
  }
  const bool surrogate = code_point >= 0xD800 && code_point <= 0xDFFF;
  if (code_point < minimum || surrogate || code_point > 0x10FFFF) return 0;
  return length;
}

}  // namespace

absl::StatusOr<Method> FindMethod(absl::string_view name) {
  const pb::ServiceDescriptor* service =
      pb::DescriptorPool::generated_pool()->FindServiceByName(kServiceName);
  const pb::MethodDescriptor* descriptor =
      service == nullptr ? nullptr
                         : service->FindMethodByName(std::string(name));
  if (descriptor == nullptr) {
    return absl::NotFoundError(
        absl::StrCat(kServiceName, " has no method \"", name, "\""));
  }
  Method method;
  method.descriptor = descriptor;
  method.path =
      absl::StrCat("/", service->full_name(), "/", descriptor->name());
  if (descriptor->client_streaming()) {
    method.shape = CallShape::kClientStreaming;
  } else if (descriptor->server_streaming()) {
    method.shape = CallShape::kServerStreaming;
  }
  return method;
}

absl::StatusOr<std::string> JsonToRequest(const Method& method,
                                          absl::string_view json) {
  const pb::Descriptor* type = method.descriptor->input_type();
  std::unique_ptr<pb::Message> request = NewMessage(type);
  if (absl::StripAsciiWhitespace(json).empty()) json = "{}";
  pb::util::JsonParseOptions options;
  options.ignore_unknown_fields = false;
  const pb::util::Status parsed = pb::util::JsonStringToMessage(
      pb::StringPiece(json.data(), json.size()), request.get(), options);
  if (!parsed.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "invalid JSON for ", type->full_name(), ": ",
        absl::string_view(parsed.message().data(), parsed.message().size())));
  }
  std::string binary;
  if (!request->SerializeToString(&binary)) {
    return absl::InvalidArgumentError(
        absl::StrCat("cannot encode the ", type->full_name()));
  }
  return binary;
}

absl::StatusOr<std::string> ResponseToJson(const Method& method,
                                           absl::string_view binary) {
  const pb::Descriptor* type = method.descriptor->output_type();
  std::unique_ptr<pb::Message> response = NewMessage(type);
  if (!response->ParseFromArray(binary.data(),
                                static_cast<int>(binary.size()))) {
    return absl::InternalError(absl::StrCat("the server's ", type->full_name(),
                                            " does not parse (", binary.size(),
                                            " bytes)"));
  }
  pb::util::JsonPrintOptions options;
  options.always_print_primitive_fields = true;
  options.preserve_proto_field_names = false;
  std::string json;
  const pb::util::Status printed =
      pb::util::MessageToJsonString(*response, &json, options);
  if (!printed.ok()) {
    return absl::InternalError(absl::StrCat(
        "cannot print the ", type->full_name(), " as JSON: ",
        absl::string_view(printed.message().data(), printed.message().size())));
  }
  return json;
}

int HttpStatusFor(absl::StatusCode code) {
  switch (code) {
    case absl::StatusCode::kOk:
      return 200;
    case absl::StatusCode::kInvalidArgument:
    case absl::StatusCode::kFailedPrecondition:
    case absl::StatusCode::kOutOfRange:
      return 400;
    case absl::StatusCode::kUnauthenticated:
      return 401;
    case absl::StatusCode::kPermissionDenied:
      return 403;
    case absl::StatusCode::kNotFound:
      return 404;
    case absl::StatusCode::kAlreadyExists:
    case absl::StatusCode::kAborted:
      return 409;
    case absl::StatusCode::kResourceExhausted:
      return 429;
    case absl::StatusCode::kCancelled:
      return 499;
    case absl::StatusCode::kUnimplemented:
      return 501;
    case absl::StatusCode::kUnavailable:
      return 503;
    case absl::StatusCode::kDeadlineExceeded:
      return 504;
    default:
      return 500;
  }
}

std::string JsonQuote(absl::string_view text) {
  std::string out = "\"";
  out.reserve(text.size() + 2);
  for (size_t i = 0; i < text.size();) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    if (c == '"' || c == '\\') {
      out.push_back('\\');
      out.push_back(static_cast<char>(c));
    } else if (c == '\n') {
      out += "\\n";
    } else if (c < 0x20 || c == 0x7F) {
      out += absl::StrFormat("\\u%04x", c);
    } else {
      const size_t length = Utf8SequenceLength(text, i);
      if (length == 0) {
        out += "\xEF\xBF\xBD";  // U+FFFD for one bad byte
        ++i;
        continue;
      }
      out.append(text.data() + i, length);
      i += length;
      continue;
    }
    ++i;
  }
  out.push_back('"');
  return out;
}

std::string ErrorJson(const absl::Status& status) {
  return absl::StrCat(
      "{\"code\":", static_cast<int>(status.code()),
      ",\"status\":", JsonQuote(absl::StatusCodeToString(status.code())),
      ",\"message\":", JsonQuote(status.message()), "}");
}

std::string ResultLine(absl::string_view message_json) {
  return absl::StrCat("{\"result\":", message_json, "}\n");
}

std::string ErrorLine(const absl::Status& status) {
  return absl::StrCat("{\"error\":", ErrorJson(status), "}\n");
}

}  // namespace evo::web
