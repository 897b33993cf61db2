# The service layer, in these parts, each depending only on those before it
# (and evo_metrics, evod --metrics, over the engine and the store):
#   evo_engine   queues, workers, breeding and progress (engine.cc) and the
#                evaluator they call (evaluator.cc): no gRPC, no protobuf;
#   evo_api      proto <-> domain conversion, resource names, page tokens
#                (api_library.cmake): no gRPC, store or engine;
#   evo_service  the gRPC handlers (evo_service*.cc) and what only they need
#                (auth, access, quotas, streams, logs);
#   evo_remote_evaluator  the engine's evaluator over an evaluator fleet.

add_library(evo_engine STATIC
  engine.cc
  engine_coordination.cc
  evaluator.cc
)
evo_target_options(evo_engine)
target_link_libraries(evo_engine PUBLIC
  evo_storage evo_evolution evo_sim
  absl::status absl::statusor absl::strings absl::synchronization absl::time)

include(api_library.cmake)
evo_api_library(evo_api evo_proto)

add_library(evo_service STATIC
  access.cc
  auth.cc
  call_log.cc
  evaluation_gate.cc
  malformed_request.cc
  evo_service.cc
  evo_service_evaluate.cc
  evo_service_evolution.cc
  evo_service_gallery.cc
  evo_service_gait_map.cc
  evo_service_sessions.cc
  evo_service_genomes.cc
  offspring.cc
  rounding.cc
  stream_recheck.cc
)
evo_target_options(evo_service)
target_link_libraries(evo_service PUBLIC
  evo_engine evo_api evo_proto evo_storage evo_evolution evo_sim
  absl::status absl::statusor absl::strings absl::str_format
  absl::synchronization absl::time
  OpenSSL::Crypto)

# evod --evaluators: the engine's evaluator over a fleet of `evod evaluator`s
# (a gRPC client of BatchEvaluate).
add_library(evo_remote_evaluator STATIC remote_evaluator.cc)
evo_target_options(evo_remote_evaluator)
target_link_libraries(evo_remote_evaluator PUBLIC
  evo_engine evo_api evo_proto
  absl::status absl::statusor absl::strings absl::synchronization absl::time)

# evod --metrics: Prometheus text over HTTP (prometheus-cpp's civetweb
# exposer), apart so that only evod links it.
add_library(evo_metrics STATIC metrics.cc)
evo_target_options(evo_metrics)
target_link_libraries(evo_metrics PUBLIC
  evo_service evo_engine evo_storage evo_remote_evaluator
  prometheus-cpp::pull prometheus-cpp::core
  absl::status absl::statusor absl::strings)
