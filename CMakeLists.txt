cmake_minimum_required(VERSION 3.25)
project(evo VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

# -DEVO_FUZZ=ON (with clang): a separate tree with only the libFuzzer targets
# of tests/fuzz and what they need (protos, evo_sim, evo_evolution, the
# service's conversion and validation sources), all built with sanitizers.
option(EVO_FUZZ "Build only the libFuzzer targets (tests/fuzz; needs clang)" OFF)

find_package(absl CONFIG REQUIRED)
find_package(Protobuf REQUIRED)   # module mode on Debian
if(NOT EVO_FUZZ)
  find_package(GTest CONFIG REQUIRED)
  find_package(benchmark CONFIG REQUIRED)
  find_package(gRPC CONFIG REQUIRED)
  find_package(SQLite3 REQUIRED)
  find_package(OpenSSL REQUIRED)  # libcrypto: SHA-256 of API tokens
  find_package(Threads REQUIRED)
  find_package(prometheus-cpp CONFIG REQUIRED)  # evod --metrics
endif()

enable_testing()

# -Wall -Wextra on every target of ours; warnings are errors only with EVO_WERROR,
# which scripts/build (and so scripts/test and CI) turns on. A user's build with
# another compiler version must not stop on a warning that version adds.
option(EVO_WERROR "Treat compiler warnings as errors (CI turns this on)" OFF)

function(evo_target_options target)
  target_compile_options(${target} PRIVATE -Wall -Wextra)
  if(EVO_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
  target_include_directories(${target} PUBLIC ${PROJECT_SOURCE_DIR})
endfunction()

# evo_version.h (EVO_VERSION, EVO_GIT_COMMIT) for --version, regenerated at
# every build so that the commit is never stale; evo_use_version(target) lets a
# target include it.
set(EVO_GENERATED_DIR ${CMAKE_BINARY_DIR}/generated)
add_custom_target(evo_version
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
          -DVERSION=${PROJECT_VERSION} -DOUT=${EVO_GENERATED_DIR}/evo_version.h
          -P ${PROJECT_SOURCE_DIR}/scripts/version.cmake
  BYPRODUCTS ${EVO_GENERATED_DIR}/evo_version.h
  VERBATIM)
function(evo_use_version target)
  add_dependencies(${target} evo_version)
  target_include_directories(${target} PRIVATE ${EVO_GENERATED_DIR})
endfunction()

# The simulation's floating point must not depend on the compiler's mood: no fused
# multiply-add contraction, no fast-math, no -march (x86-64 then uses SSE2 doubles,
# never x87). -fno-math-errno only lets sqrt inline; it changes no result.
# docs/model.md 5.6.
set(EVO_DETERMINISTIC_FP_FLAGS -ffp-contract=off -fno-fast-math -fno-math-errno)

if(EVO_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "EVO_FUZZ needs clang: CXX=clang++ cmake -DEVO_FUZZ=ON ...")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined
    -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
  add_subdirectory(server/sim)
  add_subdirectory(server/evolution)
  add_subdirectory(tests/fuzz)
  return()
endif()

add_subdirectory(proto)
add_subdirectory(server)
option(EVO_BUILD_CLIENT "Build the evo client (CLI, C++ client library)" ON)
if(EVO_BUILD_CLIENT)
  add_subdirectory(client)
endif()
add_subdirectory(tests)
