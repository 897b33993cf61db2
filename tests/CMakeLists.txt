include(GoogleTest)

# evo_test(NAME SOURCES... LIBS ... [PREFIX P]): one gtest binary, registered
# test by test (as P.Suite.Name with a PREFIX, for sources built twice).
function(evo_test name)
  cmake_parse_arguments(ARG "" "PREFIX" "SOURCES;LIBS;PROPERTIES" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  evo_target_options(${name})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gmock GTest::gtest_main)
  set(prefix "")
  if(ARG_PREFIX)
    set(prefix "${ARG_PREFIX}.")
  endif()
  # A GTEST_SKIP shows in ctest as "Skipped" (with its reason in the output),
  # never as "Passed".
  # PROPERTIES adds ctest properties to every test (FIXTURES_REQUIRED postgres).
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600
    SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]" ${ARG_PROPERTIES}
    TEST_PREFIX "${prefix}")
endfunction()

# The tests' PostgreSQL. ctest starts one server for the whole run (fixture
# "postgres": every test that needs it lists FIXTURES_REQUIRED postgres) and
# stops it at the end; a test binary run by hand starts its own
# (postgres_server.cc). Its directory is per build tree, under /tmp: the
# server's socket path must be short, and reachable by Debian's postgres user
# when the tests run as root.
string(MD5 EVO_BUILD_HASH "${CMAKE_BINARY_DIR}")
string(SUBSTRING "${EVO_BUILD_HASH}" 0 10 EVO_BUILD_HASH)
set(EVO_TEST_POSTGRES_DIR "/tmp/evo-test-postgres-${EVO_BUILD_HASH}")

add_subdirectory(base)
add_subdirectory(sim)
add_subdirectory(evolution)
add_subdirectory(storage)
add_subdirectory(service)
add_subdirectory(web)
add_subdirectory(bench)
add_subdirectory(client)
add_subdirectory(deploy)
