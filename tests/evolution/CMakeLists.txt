evo_test(evolution_random_test SOURCES random_test.cc LIBS evo_evolution)
evo_test(evolution_operators_test SOURCES operators_test.cc LIBS evo_evolution)
evo_test(evolution_breeding_test SOURCES breeding_test.cc LIBS evo_evolution)
evo_test(evolution_settings_test SOURCES settings_test.cc LIBS evo_evolution)
