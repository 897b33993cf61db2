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
  target_link_libraries(service_bench PRIVATE evo_test_evod evo_client_lib evo_service)
endif()
