# The client side: a C++ client library of the evo.v1 API, an SVG renderer of
# motion traces, the `evo` command-line client (cli/) and a Python module and
# example (python/, run with Debian's /usr/bin/python3; nothing to build).

# evo_client_lib: EvoClient, one method per RPC (evo_client.h).
add_library(evo_client_lib STATIC
  evo_client.cc
  evo_client.h
  status_conversion.h
)
evo_target_options(evo_client_lib)
target_link_libraries(evo_client_lib PUBLIC
  evo_proto absl::status absl::statusor absl::strings absl::time absl::span
  Threads::Threads)

# evo_svg: motion traces as animated SVG (svg.h).
add_library(evo_svg STATIC
  svg.cc
  svg.h
)
evo_target_options(evo_svg)
target_link_libraries(evo_svg PUBLIC
  evo_proto absl::status absl::statusor absl::strings absl::span)

add_subdirectory(cli)
