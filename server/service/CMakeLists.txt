# The gRPC service layer: evo.v1 on top of storage, evolution and sim.
add_library(evo_service STATIC
  access.cc
  auth.cc
  call_log.cc
  convert.cc
  engine.cc
  evaluation_gate.cc
  evaluator.cc
  malformed_request.cc
  evo_service.cc
  evo_service_evolution.cc
  evo_service_gallery.cc
  evo_service_sessions.cc
  evo_service_genomes.cc
  names.cc
  offspring.cc
  page_token.cc
  rounding.cc
  stream_recheck.cc
)
evo_target_options(evo_service)
target_link_libraries(evo_service PUBLIC
  evo_proto evo_storage evo_evolution evo_sim
  absl::status absl::statusor absl::strings absl::str_format
  absl::synchronization absl::time
  OpenSSL::Crypto)
