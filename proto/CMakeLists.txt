# evo_proto: the generated C++ messages and gRPC stubs of proto/evo/v1/*.proto.
# Generated types stop at the service layer and the clients (one conversion file
# each side); nothing below server/service sees them.
add_library(evo_proto STATIC evo/v1/evo.proto)
target_link_libraries(evo_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
target_include_directories(evo_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
protobuf_generate(TARGET evo_proto LANGUAGE cpp
  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})
protobuf_generate(TARGET evo_proto LANGUAGE grpc
  GENERATE_EXTENSIONS .grpc.pb.h .grpc.pb.cc
  PLUGIN "protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>"
  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})

# Python stubs for client/python (Debian's /usr/bin/python3 with python3-grpcio).
set(EVO_PY_OUT ${CMAKE_CURRENT_BINARY_DIR}/python)
find_program(GRPC_PYTHON_PLUGIN grpc_python_plugin REQUIRED)
add_custom_command(
  OUTPUT ${EVO_PY_OUT}/evo/v1/evo_pb2.py ${EVO_PY_OUT}/evo/v1/evo_pb2_grpc.py
  COMMAND ${CMAKE_COMMAND} -E make_directory ${EVO_PY_OUT}
  COMMAND protobuf::protoc -I ${CMAKE_CURRENT_SOURCE_DIR}
          --python_out=${EVO_PY_OUT} --grpc_python_out=${EVO_PY_OUT}
          --plugin=protoc-gen-grpc_python=${GRPC_PYTHON_PLUGIN}
          ${CMAKE_CURRENT_SOURCE_DIR}/evo/v1/evo.proto
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/evo/v1/evo.proto
  COMMENT "Generating Python stubs for evo.v1")
add_custom_target(evo_proto_python ALL
  DEPENDS ${EVO_PY_OUT}/evo/v1/evo_pb2.py ${EVO_PY_OUT}/evo/v1/evo_pb2_grpc.py)
