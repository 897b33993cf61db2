# evo_web: evod's HTTP/JSON gateway (proto/evo/v1/HTTP.md) and the web studio's
# files. A client of the evo.v1 API through the server's in-process channel,
# like the CLI: it depends on the generated protos, grpc++ and cpp-httplib,
# never on server/service or server/storage.
find_package(PkgConfig REQUIRED)
# Debian's cpp-httplib is a compiled library: its pkg-config Cflags
# (-DCPPHTTPLIB_OPENSSL_SUPPORT ...) must match the build of the .so.
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)
find_package(ZLIB REQUIRED)
include(${CMAKE_CURRENT_SOURCE_DIR}/embed_static.cmake)

# The files served under /static/: everything in static/ (re-globbed on every
# build, so an added file is picked up) and the vendor files from npm
# (scripts/setup runs `npm ci` in server/web).
set(EVO_WEB_STATIC_DIR ${CMAKE_CURRENT_SOURCE_DIR}/static)
set(EVO_WEB_NODE_MODULES ${CMAKE_CURRENT_SOURCE_DIR}/node_modules)
set(EVO_WEB_VENDOR
  vendor/three.module.js=three/build/three.module.js
  vendor/three.core.js=three/build/three.core.js
  vendor/three-LICENSE.txt=three/LICENSE
  vendor/uPlot.esm.js=uplot/dist/uPlot.esm.js
  vendor/uPlot.min.css=uplot/dist/uPlot.min.css
  vendor/uPlot-LICENSE.txt=uplot/LICENSE)
file(GLOB_RECURSE EVO_WEB_STATIC_FILES CONFIGURE_DEPENDS
  RELATIVE ${EVO_WEB_STATIC_DIR} ${EVO_WEB_STATIC_DIR}/*)
if(NOT "index.html" IN_LIST EVO_WEB_STATIC_FILES)
  message(FATAL_ERROR "server/web/static/index.html is missing")
endif()
set(EVO_WEB_EMBEDDED "")
foreach(file IN LISTS EVO_WEB_STATIC_FILES)
  # Editor and system leftovers (.swp, .DS_Store, backup~) are not served.
  if(NOT file MATCHES "(^|/)\\." AND NOT file MATCHES "~$")
    list(APPEND EVO_WEB_EMBEDDED "${file}=${EVO_WEB_STATIC_DIR}/${file}")
  endif()
endforeach()
foreach(entry IN LISTS EVO_WEB_VENDOR)
  string(REGEX REPLACE "^[^=]*=" "" from "${entry}")
  if(NOT EXISTS ${EVO_WEB_NODE_MODULES}/${from})
    message(FATAL_ERROR "server/web/node_modules/${from} is missing: run "
      "scripts/setup (it runs `npm ci` in server/web)")
  endif()
  string(REGEX REPLACE "=" "=${EVO_WEB_NODE_MODULES}/" entry "${entry}")
  list(APPEND EVO_WEB_EMBEDDED "${entry}")
endforeach()
set(EVO_WEB_EMBEDDED_CC ${CMAKE_CURRENT_BINARY_DIR}/static_files_embedded.cc)
evo_web_embed_static(OUTPUT ${EVO_WEB_EMBEDDED_CC} FILES ${EVO_WEB_EMBEDDED})

add_library(evo_web STATIC
  generic_call.cc
  gzip.cc
  http_gateway.cc
  json_transcoder.cc
  request_checks.cc
  static_assets.cc
  ${EVO_WEB_EMBEDDED_CC}
)
evo_target_options(evo_web)
target_link_libraries(evo_web PUBLIC
  evo_proto gRPC::grpc++ PkgConfig::HTTPLIB ZLIB::ZLIB
  absl::status absl::statusor absl::strings absl::span)
