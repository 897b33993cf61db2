# Client tests: the SVG renderer; EvoClient and the evo binary against an
# in-process fake of the Evo service (fake_evo.h). Integration tests against
# the real evod live with the service (tests/service).
if(NOT TARGET evo_client_lib)
  return()  # the client is not built (EVO_BUILD_CLIENT=OFF)
endif()
evo_test(client_svg_test SOURCES svg_test.cc LIBS evo_svg absl::strings)
evo_test(client_evo_client_test SOURCES evo_client_test.cc fake_evo.h
  LIBS evo_client_lib absl::strings absl::time)
evo_test(client_cli_test SOURCES cli_test.cc fake_evo.h
  LIBS evo_cli_lib absl::strings)
evo_test(client_path_file_test SOURCES path_file_test.cc LIBS evo_cli_lib)
target_compile_definitions(client_cli_test PRIVATE EVO_BINARY="$<TARGET_FILE:evo>")
add_dependencies(client_cli_test evo)
add_test(NAME evo_bash_completion_test
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/completion_test.sh $<TARGET_FILE:evo>
          ${PROJECT_SOURCE_DIR}/client/cli/evo-completion.bash)

# client/python (evo_client.py, example.py) against a grpcio fake, on Debian's
# python3 with the stubs of evo_proto_python.
if(EXISTS /usr/bin/python3)
  add_test(NAME client_python_test
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/python_client_test.py
            ${CMAKE_BINARY_DIR}/proto/python)
  set_tests_properties(client_python_test PROPERTIES TIMEOUT 120)
endif()
