# Test-only protos: the standard health and reflection protocols, to call the
# server's built-in services (Debian ships their server side but not the .protos).
add_library(evo_test_protos STATIC protos/health.proto protos/reflection.proto)
target_link_libraries(evo_test_protos PUBLIC protobuf::libprotobuf gRPC::grpc++)
target_include_directories(evo_test_protos PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
protobuf_generate(TARGET evo_test_protos LANGUAGE cpp
  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR} PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})
protobuf_generate(TARGET evo_test_protos LANGUAGE grpc
  GENERATE_EXTENSIONS .grpc.pb.h .grpc.pb.cc
  PLUGIN "protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>"
  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR} PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})

# A real evod child process for integration tests.
add_library(evo_test_evod STATIC evod_process.cc)
evo_target_options(evo_test_evod)
target_link_libraries(evo_test_evod PUBLIC absl::status absl::statusor absl::strings
  GTest::gtest Threads::Threads)
target_compile_definitions(evo_test_evod PRIVATE EVOD_PATH="$<TARGET_FILE:evod>")
add_dependencies(evo_test_evod evod)

# Unit tests of the service layer's own modules.
evo_test(service_names_test SOURCES names_test.cc LIBS evo_service)
evo_test(service_page_token_test SOURCES page_token_test.cc LIBS evo_service)
evo_test(service_convert_test SOURCES convert_test.cc LIBS evo_service)
evo_test(service_auth_test SOURCES auth_test.cc LIBS evo_service)
evo_test(service_call_log_test SOURCES call_log_test.cc LIBS evo_service)
evo_test(service_evaluation_gate_test SOURCES evaluation_gate_test.cc
  LIBS evo_service)
evo_test(service_access_test SOURCES access_test.cc LIBS evo_service)
evo_test(service_remote_evaluator_test SOURCES remote_evaluator_test.cc
  LIBS evo_remote_evaluator evo_service)
evo_test(service_offspring_test SOURCES offspring_test.cc LIBS evo_service)
evo_test(service_rounding_test SOURCES rounding_test.cc LIBS evo_service)
evo_test(service_stream_recheck_test SOURCES stream_recheck_test.cc
  LIBS evo_service)
evo_test(service_stream_read_ahead_test SOURCES stream_read_ahead_test.cc
  LIBS evo_service)

# Integration tests against a real evod.
if(EVO_BUILD_CLIENT)
  evo_test(evod_rpc_test SOURCES evod_rpc_test.cc
    LIBS evo_test_evod evo_client_lib evo_test_protos evo_sim)
  evo_test(evod_evolution_test SOURCES evod_evolution_test.cc
    LIBS evo_test_evod evo_client_lib)
  evo_test(evod_fitness_path_test SOURCES evod_fitness_path_test.cc
    LIBS evo_test_evod evo_client_lib evo_sim)
  evo_test(evod_transplant_test SOURCES evod_transplant_test.cc
    LIBS evo_test_evod evo_client_lib evo_evolution)
  evo_test(evod_gait_map_test SOURCES evod_gait_map_test.cc
    LIBS evo_test_evod evo_client_lib)
  evo_test(evod_stats_test SOURCES evod_stats_test.cc
    LIBS evo_test_evod evo_client_lib)
  evo_test(evod_metrics_test SOURCES evod_metrics_test.cc
    LIBS evo_test_evod evo_client_lib PkgConfig::HTTPLIB)
  evo_test(evod_fleet_test SOURCES evod_fleet_test.cc
    LIBS evo_test_evod evo_client_lib evo_test_protos evo_sim PkgConfig::HTTPLIB)
  evo_test(evod_postgres_test SOURCES evod_postgres_test.cc
    LIBS evo_test_evod evo_client_lib evo_test_postgres PkgConfig::HTTPLIB
    PROPERTIES FIXTURES_REQUIRED postgres)
  evo_test(evod_disk_full_test SOURCES evod_disk_full_test.cc
    LIBS evo_test_evod evo_client_lib)
  evo_test(evod_clients_test SOURCES evod_clients_test.cc
    LIBS evo_test_evod evo_client_lib)
  target_compile_definitions(evod_clients_test PRIVATE
    EVO_CLI_PATH="$<TARGET_FILE:evo>"
    EVO_SIM_PATH="$<TARGET_FILE:evo-sim>"
    EVO_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    EVO_PY_STUBS="${PROJECT_BINARY_DIR}/proto/python")
  add_dependencies(evod_clients_test evo evo-sim evo_proto_python)
  evo_test(evod_auth_test SOURCES evod_auth_test.cc
    LIBS evo_test_evod evo_client_lib evo_test_protos)
  target_compile_definitions(evod_auth_test PRIVATE
    EVO_CLI_PATH="$<TARGET_FILE:evo>"
    EVO_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    EVO_PY_STUBS="${PROJECT_BINARY_DIR}/proto/python")
  add_dependencies(evod_auth_test evo evo_proto_python)
  evo_test(evod_crash_test SOURCES evod_crash_test.cc
    LIBS evo_test_evod evo_client_lib SQLite::SQLite3)
  evo_test(evod_sessions_test SOURCES evod_sessions_test.cc
    LIBS evo_test_evod evo_client_lib)
  target_compile_definitions(evod_sessions_test PRIVATE
    EVO_CLI_PATH="$<TARGET_FILE:evo>")
  add_dependencies(evod_sessions_test evo)
endif()

if(EVO_BUILD_CLIENT)
  evo_test(evod_sharing_test SOURCES evod_sharing_test.cc
    LIBS evo_test_evod evo_client_lib absl::synchronization)
  target_compile_definitions(evod_sharing_test PRIVATE
    EVO_CLI_PATH="$<TARGET_FILE:evo>")
  add_dependencies(evod_sharing_test evo)
endif()

# Bad input (issue 5): every kind of malformed request against a real evod.
if(EVO_BUILD_CLIENT)
  evo_test(evod_bad_input_test SOURCES evod_bad_input_test.cc
    evod_bad_input_names.cc
    LIBS evo_test_evod evo_client_lib)
endif()

# Open streams end when their caller loses access (issue 10).
if(EVO_BUILD_CLIENT)
  evo_test(evod_stream_access_test SOURCES evod_stream_access_test.cc
    LIBS evo_test_evod evo_client_lib absl::synchronization)
  target_compile_definitions(evod_stream_access_test PRIVATE
    EVO_CLI_PATH="$<TARGET_FILE:evo>")
  add_dependencies(evod_stream_access_test evo)
endif()
