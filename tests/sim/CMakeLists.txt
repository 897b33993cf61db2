evo_test(sim_math_test SOURCES math_test.cc LIBS evo_sim)
evo_test(sim_series_test SOURCES series_test.cc LIBS evo_sim)
evo_test(sim_species_test SOURCES species_test.cc LIBS evo_sim)
evo_test(sim_physics2d_test SOURCES physics2d_test.cc LIBS evo_sim)
