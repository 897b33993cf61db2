evo_test(sim_math_test SOURCES math_test.cc LIBS evo_sim)
evo_test(sim_series_test SOURCES series_test.cc LIBS evo_sim)
evo_test(sim_species_test SOURCES species_test.cc LIBS evo_sim)
evo_test(sim_physics2d_test SOURCES physics2d_test.cc LIBS evo_sim)
evo_test(sim_physics3d_test SOURCES physics3d_test.cc LIBS evo_sim)
evo_test(sim_settings_test SOURCES settings_test.cc LIBS evo_sim)
evo_test(sim_evaluate_test SOURCES evaluate_test.cc LIBS evo_sim)
evo_test(sim_path_test SOURCES path_test.cc LIBS evo_sim)

# The lanes through simd2.h's portable form (no SSE2 instructions), on this
# machine too: the same golden hashes, lanes equal to lone runs, and the same
# physics, as on SSE2 (tests named portable.Suite.Name).
evo_test(sim_portable_test SOURCES evaluate_test.cc physics2d_test.cc
  LIBS evo_sim_portable PREFIX portable)
