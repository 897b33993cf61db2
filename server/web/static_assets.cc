#include "server/web/static_assets.h"

#include <algorithm>
#include <vector>

#include "absl/strings/match.h"

namespace evo::web {
namespace {

struct TypeByExtension {
  absl::string_view extension;
  absl::string_view content_type;
  bool compressible;
};

constexpr TypeByExtension kTypes[] = {
    {".html", "text/html; charset=utf-8", true},
    {".js", "text/javascript", true},
    {".mjs", "text/javascript", true},
    {".css", "text/css", true},
    {".svg", "image/svg+xml", true},
    {".png", "image/png", false},
    {".json", "application/json", true},
    {".txt", "text/plain; charset=utf-8", true},
};

const TypeByExtension* TypeOf(absl::string_view path) {
  for (const TypeByExtension& type : kTypes) {
    if (absl::EndsWithIgnoreCase(path, type.extension)) return &type;
  }
  return nullptr;
}

std::vector<StaticAsset> MakeTable() {
  std::vector<StaticAsset> assets;
  for (const internal::EmbeddedFile& file : internal::EmbeddedFiles()) {
    const TypeByExtension* type = TypeOf(file.path);
    assets.push_back(StaticAsset{
        .path = file.path,
        .content_type = ContentTypeFor(file.path),
        .data = absl::string_view(file.begin,
                                  static_cast<size_t>(file.end - file.begin)),
        .compressible = type != nullptr && type->compressible,
    });
  }
  std::sort(assets.begin(), assets.end(),
            [](const StaticAsset& a, const StaticAsset& b) {
              return a.path < b.path;
            });
  return assets;
}

}  // namespace

absl::Span<const StaticAsset> StaticAssets() {
  static const std::vector<StaticAsset>* const kAssets =
      new std::vector<StaticAsset>(MakeTable());
  return *kAssets;
}

const StaticAsset* FindStaticAsset(absl::string_view path) {
  const absl::Span<const StaticAsset> assets = StaticAssets();
  const auto it = std::lower_bound(
      assets.begin(), assets.end(), path,
      [](const StaticAsset& a, absl::string_view p) { return a.path < p; });
  return it != assets.end() && it->path == path ? &*it : nullptr;
}

absl::string_view ContentTypeFor(absl::string_view path) {
  const TypeByExtension* type = TypeOf(path);
  return type == nullptr ? "application/octet-stream" : type->content_type;
}

}  // namespace evo::web
