# sim_bench: Google Benchmark timings of the simulation core (scripts/bench runs it).
# Built with everything else, but not a ctest test: timings are not pass/fail.
add_executable(sim_bench sim_bench.cc)
evo_target_options(sim_bench)
target_link_libraries(sim_bench PRIVATE evo_sim benchmark::benchmark)
