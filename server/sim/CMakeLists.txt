# The pure simulation core: no I/O, threads, clocks, protobuf or SQLite.
add_library(evo_sim STATIC
  body.cc
  evaluate.cc
  math.cc
  model.cc
  physics2d.cc
  physics3d.cc
  series.cc
  settings.cc
  species.cc
)
evo_target_options(evo_sim)
target_compile_options(evo_sim PRIVATE ${EVO_DETERMINISTIC_FP_FLAGS})
target_link_libraries(evo_sim PUBLIC absl::status absl::statusor absl::strings absl::span)
