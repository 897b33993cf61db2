// The gateway's checks of an HTTP request's headers, as pure functions of
// their values (http_gateway.cc applies them; proto/evo/v1/HTTP.md states
// them). Each returns OK or PERMISSION_DENIED / INVALID_ARGUMENT with the
// message the client gets. Thread-safe.
#ifndef EVO_SERVER_WEB_REQUEST_CHECKS_H_
#define EVO_SERVER_WEB_REQUEST_CHECKS_H_

#include "absl/status/status.h"
#include "absl/strings/string_view.h"

namespace evo::web {

// The host of a Host header value without its port: "[::1]:8080" gives
// "[::1]", "localhost:80" "localhost", "example.org" itself.
absl::string_view HostOfHostHeader(absl::string_view host_header);

// DNS-rebinding guard for a server on a loopback address: the Host header's
// host must be localhost, an IPv4 literal in 127.0.0.0/8 or [::1]
// (PERMISSION_DENIED otherwise, and for a missing Host). With
// loopback == false any Host passes.
absl::Status CheckHostHeader(absl::string_view host_header, bool loopback);

// Cross-site guard for /api: an Origin header, when present, must be
// `scheme`://`host_header` (ASCII case aside), and Sec-Fetch-Site, when
// present, "same-origin" or "none". Empty strings stand for absent headers.
// PERMISSION_DENIED "cross-origin request refused" otherwise.
absl::Status CheckSameOrigin(absl::string_view origin,
                             absl::string_view sec_fetch_site,
                             absl::string_view host_header,
                             absl::string_view scheme);

// Whether a Content-Type value is application/json (parameters such as
// charset allowed, case aside).
bool IsJsonContentType(absl::string_view content_type);

// Whether a header value can travel as gRPC metadata: printable ASCII only.
bool IsPrintableAscii(absl::string_view value);

}  // namespace evo::web

#endif  // EVO_SERVER_WEB_REQUEST_CHECKS_H_
