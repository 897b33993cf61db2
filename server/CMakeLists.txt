add_subdirectory(sim)

# evo-sim: evaluates one genome in-process, without a server (diagnostics, demos).
add_executable(evo-sim tools/evo_sim.cc)
evo_target_options(evo-sim)
target_link_libraries(evo-sim PRIVATE evo_sim absl::strings absl::status absl::statusor)
