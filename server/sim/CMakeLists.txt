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
# PUBLIC: math.h's inline functions are compiled into every user of the library, and
# they must round the same way everywhere.
target_compile_options(evo_sim PUBLIC ${EVO_DETERMINISTIC_FP_FLAGS})
# -O3 changes no rounding (without fast-math nothing is reassociated); it unrolls the
# per-lane loops of the lockstep step.
target_compile_options(evo_sim PRIVATE -O3)
target_link_libraries(evo_sim PUBLIC absl::status absl::statusor absl::strings absl::span)
