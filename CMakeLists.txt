cmake_minimum_required(VERSION 3.25)
project(evo VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

find_package(absl CONFIG REQUIRED)
find_package(GTest CONFIG REQUIRED)
find_package(benchmark CONFIG REQUIRED)
find_package(Protobuf REQUIRED)   # module mode on Debian
find_package(gRPC CONFIG REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(OpenSSL REQUIRED)  # libcrypto: SHA-256 of API tokens
find_package(Threads REQUIRED)

enable_testing()

# Warnings as errors on every target of ours.
function(evo_target_options target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Werror)
  target_include_directories(${target} PUBLIC ${PROJECT_SOURCE_DIR})
endfunction()

# The simulation's floating point must not depend on the compiler's mood: no fused
# multiply-add contraction, no fast-math, no -march (x86-64 then uses SSE2 doubles,
# never x87). -fno-math-errno only lets sqrt inline; it changes no result.
# MODEL.md section 5.
set(EVO_DETERMINISTIC_FP_FLAGS -ffp-contract=off -fno-fast-math -fno-math-errno)

add_subdirectory(proto)
add_subdirectory(server)
option(EVO_BUILD_CLIENT "Build the evo client (CLI, C++ client library)" ON)
if(EVO_BUILD_CLIENT)
  add_subdirectory(client)
endif()
add_subdirectory(tests)
