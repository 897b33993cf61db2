# The HTTP gateway (server/web): unit tests of its pure parts, and integration
# tests against a real evod with --http (driven with cpp-httplib's client).
# The studio in a real browser (*.mjs here): Node's test runner drives Debian's
# chromium through playwright-core (both installed by scripts/setup) against a
# real evod. Screenshots go to build/tests/web/screenshots.
evo_test(web_json_transcoder_test SOURCES json_transcoder_test.cc LIBS evo_web)
evo_test(web_request_checks_test SOURCES request_checks_test.cc
  LIBS evo_web ZLIB::ZLIB)

if(EVO_BUILD_CLIENT)
  evo_test(evod_http_test SOURCES evod_http_test.cc
    LIBS evo_test_evod evo_client_lib PkgConfig::HTTPLIB)
  target_compile_definitions(evod_http_test PRIVATE
    EVO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

if(EVO_BUILD_CLIENT)
  find_program(EVO_NODE node REQUIRED)
  add_test(NAME studio_browser_test
    COMMAND ${EVO_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/studio_test.mjs
      --evod $<TARGET_FILE:evod> --evo $<TARGET_FILE:evo>
      --screenshots ${CMAKE_CURRENT_BINARY_DIR}/screenshots)
  set_tests_properties(studio_browser_test PROPERTIES TIMEOUT 300)
  # One cold load of each brood and 2 s of frames: the benchmark's smoke run
  # (scripts/bench runs it in full).
  add_test(NAME studio_bench_smoke
    COMMAND ${EVO_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/studio_bench.mjs
      --evod $<TARGET_FILE:evod> --runs 1 --fps-seconds 2)
  set_tests_properties(studio_bench_smoke PROPERTIES TIMEOUT 300)
endif()
