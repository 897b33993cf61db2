# libFuzzer targets (issue 5). Configured only with -DEVO_FUZZ=ON and clang (see
# the top-level CMakeLists.txt), in a tree of its own (scripts/test: build/fuzz).
# Everything here, and evo_sim and evo_evolution below it, is compiled with
# AddressSanitizer, UndefinedBehaviorSanitizer and libFuzzer's coverage.

# evo.v1 messages only (no gRPC stubs: nothing here talks to a server),
# generated into this tree.
set(EVO_FUZZ_GEN ${CMAKE_CURRENT_BINARY_DIR}/gen)
set(EVO_PROTO ${PROJECT_SOURCE_DIR}/proto/evo/v1/evo.proto)
add_custom_command(
  OUTPUT ${EVO_FUZZ_GEN}/evo/v1/evo.pb.cc ${EVO_FUZZ_GEN}/evo/v1/evo.pb.h
  COMMAND ${CMAKE_COMMAND} -E make_directory ${EVO_FUZZ_GEN}
  COMMAND protobuf::protoc -I ${PROJECT_SOURCE_DIR}/proto
          --cpp_out=${EVO_FUZZ_GEN} ${EVO_PROTO}
  DEPENDS ${EVO_PROTO}
  COMMENT "Generating C++ messages of evo.v1 for the fuzzers")
add_library(evo_fuzz_proto STATIC ${EVO_FUZZ_GEN}/evo/v1/evo.pb.cc)
target_link_libraries(evo_fuzz_proto PUBLIC protobuf::libprotobuf)
target_include_directories(evo_fuzz_proto PUBLIC ${EVO_FUZZ_GEN})

# The service layer's decoding and validation (the API conversion library,
# defined once in server/service/api_library.cmake): no store, engine or gRPC.
include(${PROJECT_SOURCE_DIR}/server/service/api_library.cmake)
evo_api_library(evo_fuzz_service evo_fuzz_proto)

add_executable(request_fuzzer request_fuzzer.cc)
evo_target_options(request_fuzzer)
target_link_libraries(request_fuzzer PRIVATE evo_fuzz_service)
target_link_options(request_fuzzer PRIVATE -fsanitize=fuzzer)

# Writes the seed corpus (committed in corpus/request_fuzzer/).
add_executable(make_corpus make_corpus.cc)
evo_target_options(make_corpus)
target_link_libraries(make_corpus PRIVATE evo_fuzz_service)
