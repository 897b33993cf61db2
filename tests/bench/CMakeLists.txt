# sim_bench: Google Benchmark timings of the simulation core (scripts/bench runs it).
# Built with everything else, but not a ctest test: timings are not pass/fail.
add_executable(sim_bench sim_bench.cc)
evo_target_options(sim_bench)
target_link_libraries(sim_bench PRIVATE evo_sim benchmark::benchmark)

# service_bench: end-to-end figures of a real evod on loopback, with the in-process
# rates they are compared with, measured in the same run (scripts/bench runs it).
if(EVO_BUILD_CLIENT)
  add_executable(service_bench service_bench.cc)
  evo_target_options(service_bench)
  target_link_libraries(service_bench PRIVATE evo_command_line evo_test_evod evo_client_lib evo_service)
  # A smoke run (2,000 genomes): it proves the bench runs end to end (it dies on
  # any failed call); its timings are not pass/fail.
  add_test(NAME service_bench_smoke COMMAND service_bench --genomes 2000)
  set_tests_properties(service_bench_smoke PROPERTIES TIMEOUT 300
    PASS_REGULAR_EXPRESSION "service_bench: done")
endif()

# fleet_bench: an evaluator fleet of `evod evaluator` processes on this machine
# against the local workers, and the coordinator's CPU per genome (scripts/bench
# runs it). The ctest is a smoke run of 2,000 genomes a round.
if(EVO_BUILD_CLIENT)
  add_executable(fleet_bench fleet_bench.cc)
  evo_target_options(fleet_bench)
  target_link_libraries(fleet_bench PRIVATE evo_command_line evo_test_evod evo_client_lib)
  add_test(NAME fleet_bench_smoke COMMAND fleet_bench --genomes 2000)
  set_tests_properties(fleet_bench_smoke PROPERTIES TIMEOUT 300
    PASS_REGULAR_EXPRESSION "fleet_bench: done")
endif()

# box2d_bench: evo's walker2d against Box2D 2.4 simulating the same five-limb chain
# with the same motor program (scripts/bench runs it). Built only where Box2D is
# installed (Debian's libbox2d-dev). The ctest is a smoke test of --quick (a few
# genomes, well under 5 s): it proves the bench runs and prints its table, so the
# bench cannot silently rot; its timings are not pass/fail.
find_package(box2d CONFIG QUIET)
if(NOT TARGET box2d::box2d)
  find_library(EVO_BOX2D_LIBRARY box2d)
  find_path(EVO_BOX2D_INCLUDE box2d/box2d.h)
  if(EVO_BOX2D_LIBRARY AND EVO_BOX2D_INCLUDE)
    add_library(box2d::box2d UNKNOWN IMPORTED)
    set_target_properties(box2d::box2d PROPERTIES
      IMPORTED_LOCATION "${EVO_BOX2D_LIBRARY}"
      INTERFACE_INCLUDE_DIRECTORIES "${EVO_BOX2D_INCLUDE}")
  endif()
endif()
if(TARGET box2d::box2d)
  add_executable(box2d_bench box2d_bench.cc)
  evo_target_options(box2d_bench)
  target_link_libraries(box2d_bench PRIVATE evo_command_line evo_sim box2d::box2d)
  add_test(NAME box2d_bench_smoke COMMAND box2d_bench --quick)
  set_tests_properties(box2d_bench_smoke PROPERTIES TIMEOUT 60
    PASS_REGULAR_EXPRESSION "ratio evo EvaluateBatch / Box2D: [0-9.]+x"
    FAIL_REGULAR_EXPRESSION "FAILED")
else()
  message(STATUS "Box2D not found: box2d_bench is not built")
endif()

# scale_bench: one generation's time, database size and evod's memory for
# populations of 100 to 100,000 walkers, a fresh real evod per size (scripts/bench
# runs it). The ctest runs --quick (sizes 20 and 200, a few seconds) as a smoke test.
if(EVO_BUILD_CLIENT)
  add_executable(scale_bench scale_bench.cc)
  evo_target_options(scale_bench)
  target_link_libraries(scale_bench PRIVATE evo_command_line evo_test_evod evo_client_lib)
  add_test(NAME scale_bench_smoke COMMAND scale_bench --quick)
  set_tests_properties(scale_bench_smoke PROPERTIES TIMEOUT 60
    PASS_REGULAR_EXPRESSION "scale_bench: 2 sizes measured"
    FAIL_REGULAR_EXPRESSION "FAILED")
endif()

# load_bench: a bounded load test of a real evod (100 clients x 60 s by default;
# scripts/bench runs it). The ctest smoke run fails on any error or busy/locked
# line in evod's stderr; it checks no timings.
if(EVO_BUILD_CLIENT)
  add_executable(load_bench load_bench.cc)
  evo_target_options(load_bench)
  target_link_libraries(load_bench PRIVATE evo_command_line evo_test_evod evo_client_lib)
  add_test(NAME load_bench_smoke
    COMMAND load_bench --clients 10 --seconds 3 --workers 2)
  set_tests_properties(load_bench_smoke PROPERTIES TIMEOUT 60)
  # The same with tokens: 3 users, each with its own population.
  add_test(NAME load_bench_users_smoke
    COMMAND load_bench --clients 9 --seconds 3 --workers 2 --users 3)
  set_tests_properties(load_bench_users_smoke PROPERTIES TIMEOUT 60)
  # fairness_bench: one user's flood against another user's small requests
  # (scripts/bench runs it in full); the smoke run checks that it completes.
  add_executable(fairness_bench fairness_bench.cc)
  evo_target_options(fairness_bench)
  target_link_libraries(fairness_bench PRIVATE evo_command_line evo_test_evod evo_client_lib)
  add_test(NAME fairness_bench_smoke
    COMMAND fairness_bench --flooders 4 --samples 20 --seconds 5 --workers 2)
  set_tests_properties(fairness_bench_smoke PROPERTIES TIMEOUT 120
    PASS_REGULAR_EXPRESSION "fairness_bench: done")
endif()

# optuna_bench.py: Optuna's ask-and-tell on SQLite against evod's
# SubmitGenomes, both with 2 worker processes (scripts/bench runs it). The
# ctest smoke run (--quick) fails if either side errors or evo reports a lock
# error; it checks no timings.
if(EVO_BUILD_CLIENT AND EXISTS /usr/bin/python3)
  add_test(NAME optuna_bench_smoke
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/optuna_bench.py
            --quick --build ${CMAKE_BINARY_DIR})
  set_tests_properties(optuna_bench_smoke PROPERTIES TIMEOUT 120)
endif()

# shared_db_bench: several coordinators on one PostgreSQL (--shared-db) against
# one alone, in one run (scripts/bench runs it). The ctest smoke needs the
# tests' PostgreSQL (fixture "postgres"); it checks no timings.
if(EVO_BUILD_CLIENT)
  add_executable(shared_db_bench shared_db_bench.cc)
  evo_target_options(shared_db_bench)
  target_link_libraries(shared_db_bench PRIVATE evo_command_line evo_test_evod
    evo_client_lib evo_test_postgres)
  add_test(NAME shared_db_bench_smoke
    COMMAND shared_db_bench --genomes 4000 --rounds 1)
  set_tests_properties(shared_db_bench_smoke PROPERTIES TIMEOUT 300
    FIXTURES_REQUIRED postgres PASS_REGULAR_EXPRESSION "shared_db_bench: done")
endif()

# store_bench: the PostgreSQL store's write and read rates beside SQLite's, in
# process, in one run (scripts/bench runs it). The ctest smoke (--quick) needs
# the tests' PostgreSQL (fixture "postgres"); it checks no timings.
add_executable(store_bench store_bench.cc)
evo_target_options(store_bench)
target_link_libraries(store_bench PRIVATE evo_command_line evo_storage
  evo_test_postgres)
add_test(NAME store_bench_smoke COMMAND store_bench --quick)
set_tests_properties(store_bench_smoke PROPERTIES TIMEOUT 120
  FIXTURES_REQUIRED postgres PASS_REGULAR_EXPRESSION "store_bench: done")
