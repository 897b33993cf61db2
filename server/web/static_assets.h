// The web studio's files, compiled into the binary (embed_static.cmake): every
// file under server/web/static/ and the vendor files taken from npm under
// server/web/node_modules/, each at its path below /static/ ("index.html",
// "vendor/three.module.js").
//
// The table is immutable and lives as long as the process; every function is
// thread-safe.
#ifndef EVO_SERVER_WEB_STATIC_ASSETS_H_
#define EVO_SERVER_WEB_STATIC_ASSETS_H_

#include "absl/strings/string_view.h"
#include "absl/types/span.h"

namespace evo::web {

struct StaticAsset {
  absl::string_view path;          // below /static/, "vendor/uPlot.esm.js"
  absl::string_view content_type;  // by extension, "text/javascript"
  absl::string_view data;          // the file's bytes, in the binary
  bool compressible;               // text worth gzip-encoding
};

// Every embedded file, sorted by path.
absl::Span<const StaticAsset> StaticAssets();

// The file at `path` below /static/, or nullptr.
const StaticAsset* FindStaticAsset(absl::string_view path);

// The Content-Type for a file name by its extension: .html, .js, .css, .svg,
// .png, .json, .txt; anything else application/octet-stream.
absl::string_view ContentTypeFor(absl::string_view path);

namespace internal {

// One file as the generated source lays it out.
struct EmbeddedFile {
  const char* path;
  const char* begin;
  const char* end;
};

// The generated table (static_files_embedded.cc), in no particular order.
absl::Span<const EmbeddedFile> EmbeddedFiles();

}  // namespace internal
}  // namespace evo::web

#endif  // EVO_SERVER_WEB_STATIC_ASSETS_H_
