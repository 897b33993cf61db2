# Layer 0: helpers every layer may use (header-only; no I/O, no gRPC).
add_library(evo_base INTERFACE)
target_include_directories(evo_base INTERFACE ${PROJECT_SOURCE_DIR})
target_link_libraries(evo_base INTERFACE absl::status absl::statusor)
