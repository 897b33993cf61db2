#include "server/web/request_checks.h"

#include <arpa/inet.h>

#include <string>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"

namespace evo::web {

absl::string_view HostOfHostHeader(absl::string_view host_header) {
  if (absl::StartsWith(host_header, "[")) {
    const size_t close = host_header.find(']');
    return close == absl::string_view::npos ? host_header
                                            : host_header.substr(0, close + 1);
  }
  const size_t colon = host_header.rfind(':');
  return colon == absl::string_view::npos ? host_header
                                          : host_header.substr(0, colon);
}

absl::Status CheckHostHeader(absl::string_view host_header, bool loopback) {
  if (!loopback) return absl::OkStatus();
  const std::string host = absl::AsciiStrToLower(HostOfHostHeader(host_header));
  in_addr v4;
  if (host == "localhost" || host == "[::1]" ||
      (inet_pton(AF_INET, host.c_str(), &v4) == 1 &&
       (ntohl(v4.s_addr) >> 24) == 127)) {
    return absl::OkStatus();
  }
  return absl::PermissionDeniedError(absl::StrCat(
      "Host \"", host_header,
      "\" refused: evod on a loopback address answers only localhost, "
      "127.0.0.0/8 and [::1] (a guard against DNS rebinding)"));
}

absl::Status CheckSameOrigin(absl::string_view origin,
                             absl::string_view sec_fetch_site,
                             absl::string_view host_header,
                             absl::string_view scheme) {
  const bool origin_ok =
      origin.empty() ||
      absl::EqualsIgnoreCase(origin, absl::StrCat(scheme, "://", host_header));
  const bool site_ok = sec_fetch_site.empty() ||
                       absl::EqualsIgnoreCase(sec_fetch_site, "same-origin") ||
                       absl::EqualsIgnoreCase(sec_fetch_site, "none");
  if (origin_ok && site_ok) return absl::OkStatus();
  return absl::PermissionDeniedError("cross-origin request refused");
}

bool IsJsonContentType(absl::string_view content_type) {
  const size_t semicolon = content_type.find(';');
  if (semicolon != absl::string_view::npos) {
    content_type = content_type.substr(0, semicolon);
  }
  return absl::EqualsIgnoreCase(absl::StripAsciiWhitespace(content_type),
                                "application/json");
}

bool IsPrintableAscii(absl::string_view value) {
  for (const char c : value) {
    if (c < 0x20 || c > 0x7E) return false;
  }
  return true;
}

}  // namespace evo::web
