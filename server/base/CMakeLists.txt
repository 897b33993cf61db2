# Layer 0: helpers every layer may use (header-only; no I/O, no gRPC).
add_library(evo_base INTERFACE)
target_include_directories(evo_base INTERFACE ${PROJECT_SOURCE_DIR})
target_link_libraries(evo_base INTERFACE absl::status absl::statusor)

# The command-line parser of evod, evo-sim, evo-gaits and the benches, over
# absl flags (pure: it sets flags and returns strings, it prints nothing).
add_library(evo_command_line command_line.cc)
evo_target_options(evo_command_line)
target_link_libraries(evo_command_line PUBLIC evo_base absl::flags
  absl::flags_reflection absl::strings absl::status absl::statusor)
