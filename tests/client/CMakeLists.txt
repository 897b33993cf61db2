# Client tests: the SVG renderer, and EvoClient against an in-process fake of
# the Evo service (integration tests against evod live with the service).
if(NOT TARGET evo_client_lib)
  return()  # the client is not built (EVO_BUILD_CLIENT=OFF)
endif()
evo_test(client_svg_test SOURCES svg_test.cc LIBS evo_svg absl::strings)
evo_test(client_evo_client_test SOURCES evo_client_test.cc
  LIBS evo_client_lib absl::strings absl::time)
