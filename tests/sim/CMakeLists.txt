evo_test(sim_math_test SOURCES math_test.cc LIBS evo_sim)
