# Layers, each depending only on those before it:
#   sim <- evolution <- storage <- service <- main (evod)
# with base (status macros, header-only) beneath them all, and web (the HTTP
# gateway), a client of the API beside them: it depends on
# the generated protos only, never on storage or service.
add_subdirectory(base)
add_subdirectory(sim)
add_subdirectory(evolution)
add_subdirectory(storage)
add_subdirectory(service)
add_subdirectory(web)

# evod: the server.
add_executable(evod main.cc evod_evaluator.cc evod_serving.cc evod_user.cc)
evo_target_options(evod)
target_link_libraries(evod PRIVATE evo_service evo_metrics evo_remote_evaluator evo_web
  evo_command_line gRPC::grpc++_reflection OpenSSL::Crypto)
evo_use_version(evod)

# evo-sim: evaluates one genome in-process, without a server (diagnostics, demos).
add_executable(evo-sim tools/evo_sim.cc)
evo_target_options(evo-sim)
target_link_libraries(evo-sim PRIVATE evo_sim evo_command_line absl::strings absl::status
  absl::statusor)
evo_use_version(evo-sim)

# evo-gaits: breeds each species under each physics version with a plain GA and
# prints the winners' gait statistics (scripts/gaits; docs/model.md 7.5).
add_executable(evo-gaits tools/evo_gaits.cc)
evo_target_options(evo-gaits)
target_link_libraries(evo-gaits PRIVATE evo_command_line evo_evolution evo_sim Threads::Threads
  absl::strings absl::status absl::statusor)
