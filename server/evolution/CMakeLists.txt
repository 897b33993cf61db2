# Pure genetic operators and breeding: no I/O, threads, clocks or storage.
add_library(evo_evolution STATIC
  breeding.cc
  gait_map.cc
  operators.cc
  random.cc
  transplant.cc
  settings.cc
)
evo_target_options(evo_evolution)
# evo_sim brings sim::SinCos and, PUBLIC, the deterministic floating-point flags:
# every lineage depends on the exact bits of Log and Gaussian.
target_link_libraries(evo_evolution PUBLIC evo_sim absl::status absl::statusor absl::strings
  absl::function_ref)
