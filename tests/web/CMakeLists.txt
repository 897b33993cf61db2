# The HTTP gateway (server/web): unit tests of its pure parts, and integration
# tests against a real evod with --http (driven with cpp-httplib's client).
# The browser tests of the studio (*.mjs here) are run by npm, not ctest.
evo_test(web_json_transcoder_test SOURCES json_transcoder_test.cc LIBS evo_web)
evo_test(web_request_checks_test SOURCES request_checks_test.cc
  LIBS evo_web ZLIB::ZLIB)

if(EVO_BUILD_CLIENT)
  evo_test(evod_http_test SOURCES evod_http_test.cc
    LIBS evo_test_evod evo_client_lib PkgConfig::HTTPLIB)
  target_compile_definitions(evod_http_test PRIVATE
    EVO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
