#include "server/web/gzip.h"

#include <zlib.h>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_split.h"

namespace evo::web {

bool AcceptsGzip(absl::string_view accept_encoding) {
  for (absl::string_view coding : absl::StrSplit(accept_encoding, ',')) {
    std::vector<absl::string_view> parts = absl::StrSplit(coding, ';');
    const std::string name =
        absl::AsciiStrToLower(absl::StripAsciiWhitespace(parts[0]));
    if (name != "gzip" && name != "*") continue;
    bool refused = false;
    for (size_t i = 1; i < parts.size(); ++i) {
      absl::string_view param = absl::StripAsciiWhitespace(parts[i]);
      double q;
      if (absl::ConsumePrefix(&param, "q=") && absl::SimpleAtod(param, &q) &&
          q <= 0) {
        refused = true;
      }
    }
    if (!refused) return true;
  }
  return false;
}

std::string Gzip(absl::string_view data, int level) {
  z_stream stream{};
  // 15 + 16: a 32 KiB window with a gzip header and trailer.
  if (deflateInit2(&stream, level, Z_DEFLATED, 15 + 16, 8,
                   Z_DEFAULT_STRATEGY) != Z_OK) {
    return std::string();
  }
  std::string out(deflateBound(&stream, data.size()), '\0');
  stream.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
  stream.avail_in = static_cast<uInt>(data.size());
  stream.next_out = reinterpret_cast<Bytef*>(out.data());
  stream.avail_out = static_cast<uInt>(out.size());
  const int result = deflate(&stream, Z_FINISH);
  out.resize(stream.total_out);
  deflateEnd(&stream);
  return result == Z_STREAM_END ? out : std::string();
}

struct GzipStream::State {
  z_stream stream{};
};

GzipStream::GzipStream(int level) : state_(std::make_unique<State>()) {
  ok_ = deflateInit2(&state_->stream, level, Z_DEFLATED, 15 + 16, 8,
                     Z_DEFAULT_STRATEGY) == Z_OK;
}

GzipStream::~GzipStream() {
  if (ok_) deflateEnd(&state_->stream);
}

std::string GzipStream::Write(absl::string_view data) {
  return Deflate(data, Z_SYNC_FLUSH);
}

std::string GzipStream::Finish() { return Deflate("", Z_FINISH); }

// Feeds `data` and drains the output until zlib has flushed all of it
// (Z_SYNC_FLUSH: output space left over; Z_FINISH: the stream's end).
std::string GzipStream::Deflate(absl::string_view data, int flush) {
  if (!ok_) return std::string();
  z_stream& stream = state_->stream;
  stream.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
  stream.avail_in = static_cast<uInt>(data.size());
  std::string out;
  char buffer[16384];
  for (;;) {
    stream.next_out = reinterpret_cast<Bytef*>(buffer);
    stream.avail_out = sizeof(buffer);
    const int result = deflate(&stream, flush);
    if (result == Z_STREAM_ERROR) {
      ok_ = false;
      return std::string();
    }
    out.append(buffer, sizeof(buffer) - stream.avail_out);
    if (flush == Z_FINISH ? result == Z_STREAM_END
                          : stream.avail_out != 0 && stream.avail_in == 0) {
      return out;
    }
  }
}

GzipCache::GzipCache(size_t slots) {
  entries_.reserve(slots);
  for (size_t i = 0; i < slots; ++i) {
    entries_.push_back(std::make_unique<Entry>());
  }
}

absl::string_view GzipCache::Get(size_t slot, absl::string_view data) {
  Entry& entry = *entries_[slot];
  std::call_once(entry.once, [&] { entry.encoded = Gzip(data, 9); });
  return entry.encoded;
}

}  // namespace evo::web
