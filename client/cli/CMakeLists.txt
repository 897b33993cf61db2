# evo: the command-line client. Everything but main() is in evo_cli_lib so that
# tests/client can test the parser and the printing.
add_library(evo_cli_lib STATIC
  args.cc
  commands_evolve.cc
  commands_genome.cc
  commands_other.cc
  commands_population.cc
  commands_gallery.cc
  commands_session.cc
  distinct.cc
  interrupt.cc
  output.cc
  path_file.cc
  progress.cc
)
evo_target_options(evo_cli_lib)
target_link_libraries(evo_cli_lib PUBLIC
  evo_client_lib evo_svg absl::status absl::statusor absl::strings
  absl::str_format absl::time absl::span Threads::Threads)

add_executable(evo main.cc)
evo_target_options(evo)
target_link_libraries(evo PRIVATE evo_cli_lib)
evo_use_version(evo)
set_target_properties(evo PROPERTIES
  RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/client)
