// gzip Content-Encoding for the gateway's responses. The gateway encodes its
// bodies itself instead of letting cpp-httplib do it: Debian's httplib is built
// with brotli, which it prefers whenever a browser accepts "br", at brotli's
// default quality 11 (about 6 s of CPU for the 1.5 MB three.core.js, against
// 60 ms for gzip at level 6).
#ifndef EVO_SERVER_WEB_GZIP_H_
#define EVO_SERVER_WEB_GZIP_H_

#include <cstddef>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "absl/strings/string_view.h"

namespace evo::web {

// Whether an Accept-Encoding header value accepts gzip: a "gzip" or "*"
// coding without q=0. Pure.
bool AcceptsGzip(absl::string_view accept_encoding);

// `data` as a gzip member at zlib `level` (1 fastest .. 9 smallest). Pure.
std::string Gzip(absl::string_view data, int level);

// One gzip member written piece by piece, for a stream whose every piece
// must reach the client at once (an NDJSON line): Write() compresses a piece
// and sync-flushes, so its output decodes to everything written so far;
// Finish() ends the member. About 300 KiB of zlib state while open. Not
// thread-safe; one per stream.
class GzipStream {
 public:
  explicit GzipStream(int level);
  GzipStream(const GzipStream&) = delete;
  GzipStream& operator=(const GzipStream&) = delete;
  ~GzipStream();

  // Whether zlib could be set up; if not, Write and Finish return "".
  bool ok() const { return ok_; }
  // The compressed bytes for `data`, flushed.
  std::string Write(absl::string_view data);
  // The member's last bytes (and trailer). Call once, after the last Write.
  std::string Finish();

 private:
  std::string Deflate(absl::string_view data, int flush);

  struct State;
  std::unique_ptr<State> state_;
  bool ok_ = false;
};

// The gzip encodings of a fixed set of immutable texts (the static files),
// each made on first use at level 9 and kept for the life of the cache.
// Thread-safe.
class GzipCache {
 public:
  // Slots 0 .. slots - 1.
  explicit GzipCache(size_t slots);

  // The gzip encoding of `data` (empty if zlib failed), made on the slot's
  // first call; `data` must be the same on every call for a slot. The view
  // lives as long as the cache. slot < slots.
  absl::string_view Get(size_t slot, absl::string_view data);

 private:
  struct Entry {
    std::once_flag once;
    std::string encoded;
  };
  std::vector<std::unique_ptr<Entry>> entries_;
};

}  // namespace evo::web

#endif  // EVO_SERVER_WEB_GZIP_H_
