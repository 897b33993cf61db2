# Real databases, no mocks: SQLite files in the test temp directory, and a real
# PostgreSQL 15 (postgres_test_server).

# The tests' PostgreSQL (EVO_TEST_POSTGRES_DIR: tests/CMakeLists.txt).
set(EVO_TEST_POSTGRES_SCRIPT "${CMAKE_CURRENT_SOURCE_DIR}/postgres_test_server")
add_test(NAME postgres.ServerStart
  COMMAND ${EVO_TEST_POSTGRES_SCRIPT} start ${EVO_TEST_POSTGRES_DIR})
set_tests_properties(postgres.ServerStart PROPERTIES FIXTURES_SETUP postgres
  TIMEOUT 120)
add_test(NAME postgres.ServerStop
  COMMAND ${EVO_TEST_POSTGRES_SCRIPT} stop ${EVO_TEST_POSTGRES_DIR})
set_tests_properties(postgres.ServerStop PROPERTIES FIXTURES_CLEANUP postgres
  TIMEOUT 120)

find_package(PostgreSQL REQUIRED)
add_library(evo_test_postgres STATIC postgres_server.cc)
evo_target_options(evo_test_postgres)
target_compile_definitions(evo_test_postgres PRIVATE
  EVO_TEST_POSTGRES_DIR="${EVO_TEST_POSTGRES_DIR}"
  EVO_TEST_POSTGRES_SCRIPT="${EVO_TEST_POSTGRES_SCRIPT}")
target_link_libraries(evo_test_postgres PUBLIC PostgreSQL::PostgreSQL
  absl::status absl::statusor absl::strings)

# The store suite: every Store method, once per backend.
set(EVO_STORE_SUITE
  store_concurrency_test.cc
  store_lineage_test.cc
  store_sessions_test.cc
  store_sharing_test.cc
  store_stats_test.cc
  store_test.cc
  store_users_test.cc)

evo_test(storage_sqlite_store_test
  SOURCES
    ${EVO_STORE_SUITE}
    batch_writer_test.cc
    file_lock_test.cc
    migrations_test.cc
    sqlite_store_wal_test.cc
    sqlite_db_test.cc
    sqlite_statements_test.cc
  LIBS evo_storage evo_test_postgres)

evo_test(storage_postgres_store_test
  PREFIX postgres
  SOURCES
    ${EVO_STORE_SUITE}
    pg_coordination_test.cc
    pg_store_test.cc
  LIBS evo_storage evo_test_postgres
  PROPERTIES FIXTURES_REQUIRED postgres)
target_compile_definitions(storage_postgres_store_test PRIVATE
  EVO_STORE_TEST_POSTGRES)
