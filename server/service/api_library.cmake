# evo_api_library(NAME PROTO): the API conversion library, convert.cc,
# names.cc and page_token.cc (proto <-> domain, resource names, page tokens),
# on the evo.v1 messages of target PROTO. No gRPC, store or engine: the
# handlers link it as evo_api (server/service/CMakeLists.txt), and the fuzz
# build links its own, instrumented, copy (tests/fuzz: evo_fuzz_api, on the
# messages alone), from this one list.
function(evo_api_library name proto)
  add_library(${name} STATIC
    ${PROJECT_SOURCE_DIR}/server/service/convert.cc
    ${PROJECT_SOURCE_DIR}/server/service/names.cc
    ${PROJECT_SOURCE_DIR}/server/service/page_token.cc)
  evo_target_options(${name})
  target_link_libraries(${name} PUBLIC ${proto} evo_evolution evo_sim
    absl::status absl::statusor absl::strings)
endfunction()
