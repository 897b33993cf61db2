# The pure simulation core: no I/O, threads, clocks, protobuf or SQLite.
set(EVO_SIM_SOURCES
  body.cc
  evaluate.cc
  math.cc
  model.cc
  physics2d.cc
  physics2d_avx2.cc
  path.cc
  physics3d.cc
  series.cc
  settings.cc
  species.cc
)
# EVO_SIM_PORTABLE: the lanes in plain doubles (simd2.h) even where SSE2 is
# there; without SSE2 (another CPU) that form is chosen anyway. Both give the
# same bits.
option(EVO_SIM_PORTABLE "The simulation without SSE2 intrinsics" OFF)

function(evo_sim_library name)
  add_library(${name} STATIC ${EVO_SIM_SOURCES})
  evo_target_options(${name})
  # PUBLIC: math.h's inline functions are compiled into every user of the
  # library, and they must round the same way everywhere.
  target_compile_options(${name} PUBLIC ${EVO_DETERMINISTIC_FP_FLAGS})
  # -O3 changes no rounding (without fast-math nothing is reassociated); it
  # unrolls the per-lane loops of the lockstep step.
  target_compile_options(${name} PRIVATE -O3)
  target_link_libraries(${name} PUBLIC absl::status absl::statusor absl::strings
    absl::span)
endfunction()

evo_sim_library(evo_sim)
if(EVO_SIM_PORTABLE)
  target_compile_definitions(evo_sim PUBLIC EVO_SIM_PORTABLE)
endif()
# The portable form beside it, for tests/sim's sim_portable_test (not in the
# fuzz build, which has no tests/sim).
if(NOT EVO_FUZZ)
  evo_sim_library(evo_sim_portable)
  target_compile_definitions(evo_sim_portable PUBLIC EVO_SIM_PORTABLE)
endif()
