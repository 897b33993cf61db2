# The durable store: SQLite and PostgreSQL behind the Store interface (store.h).
find_package(SQLite3 REQUIRED)
find_package(Threads REQUIRED)

# The migrations, embedded in the binary: migrations/NNNN_name.sql become raw string
# literals of a generated source. CONFIGURE_DEPENDS re-globs on every build, so an
# added file is picked up; DEPENDS re-runs the generator when a file changes.
set(EVO_MIGRATIONS_DIR ${PROJECT_SOURCE_DIR}/migrations)
file(GLOB EVO_MIGRATION_FILES CONFIGURE_DEPENDS ${EVO_MIGRATIONS_DIR}/*.sql)
set(EVO_MIGRATIONS_CC ${CMAKE_CURRENT_BINARY_DIR}/migrations_embedded.cc)
add_custom_command(
  OUTPUT ${EVO_MIGRATIONS_CC}
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${EVO_MIGRATIONS_CC}
          -DMIGRATIONS_DIR=${EVO_MIGRATIONS_DIR}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_migrations.cmake
  DEPENDS ${EVO_MIGRATION_FILES} ${CMAKE_CURRENT_SOURCE_DIR}/embed_migrations.cmake
  COMMENT "Embedding migrations/*.sql"
  VERBATIM)

# The PostgreSQL store's migrations, migrations/postgresql/*.sql, the same way.
find_package(PostgreSQL REQUIRED)
set(EVO_PG_MIGRATIONS_DIR ${PROJECT_SOURCE_DIR}/migrations/postgresql)
file(GLOB EVO_PG_MIGRATION_FILES CONFIGURE_DEPENDS ${EVO_PG_MIGRATIONS_DIR}/*.sql)
set(EVO_PG_MIGRATIONS_CC ${CMAKE_CURRENT_BINARY_DIR}/migrations_postgresql_embedded.cc)
add_custom_command(
  OUTPUT ${EVO_PG_MIGRATIONS_CC}
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${EVO_PG_MIGRATIONS_CC}
          -DMIGRATIONS_DIR=${EVO_PG_MIGRATIONS_DIR}
          -DFUNCTION=EmbeddedPostgresMigrations
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_migrations.cmake
  DEPENDS ${EVO_PG_MIGRATION_FILES} ${CMAKE_CURRENT_SOURCE_DIR}/embed_migrations.cmake
  COMMENT "Embedding migrations/postgresql/*.sql"
  VERBATIM)

add_library(evo_storage STATIC
  batch_writer.cc
  checkpointer.cc
  file_lock.cc
  generation_stats.cc
  migrations.cc
  open_store.cc
  pg_coordination.cc
  pg_db.cc
  pg_session_statements.cc
  pg_statements.cc
  pg_store.cc
  pg_writer.cc
  sqlite_db.cc
  sqlite_session_statements.cc
  sqlite_statements.cc
  sqlite_store.cc
  store_checks.cc
  ${EVO_MIGRATIONS_CC}
  ${EVO_PG_MIGRATIONS_CC}
)
evo_target_options(evo_storage)
# Only the types of server/evolution/breeding.h are used (header only), so the
# storage layer does not link evo_evolution.
target_link_libraries(evo_storage PUBLIC
  evo_base
  evo_sim
  SQLite::SQLite3
  PostgreSQL::PostgreSQL
  absl::status
  absl::statusor
  absl::strings
  absl::synchronization
  absl::span
  absl::function_ref
  Threads::Threads
)
