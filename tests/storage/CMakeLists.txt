# Real SQLite files in the test temp directory; no mocks.
evo_test(storage_sqlite_store_test
  SOURCES
    file_lock_test.cc
    migrations_test.cc
    sqlite_store_concurrency_test.cc
    sqlite_store_lineage_test.cc
    sqlite_store_sessions_test.cc
    sqlite_store_sharing_test.cc
    sqlite_store_stats_test.cc
    sqlite_store_test.cc
    sqlite_store_users_test.cc
    sqlite_store_wal_test.cc
    sqlite_db_test.cc
    sqlite_statements_test.cc
  LIBS evo_storage)
