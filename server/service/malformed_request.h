// Requests that do not parse. gRPC's generated handlers answer them before any
// evod code runs, with INTERNAL and an empty message (protobuf's
// InitializationErrorString, always empty in proto3), although the fault is the
// client's: typically a proto3 string field holding bytes that are not UTF-8,
// which the C++ runtime refuses while parsing. This server interceptor turns
// that answer into INVALID_ARGUMENT naming the method and the likely cause.
#ifndef EVO_SERVER_SERVICE_MALFORMED_REQUEST_H_
#define EVO_SERVER_SERVICE_MALFORMED_REQUEST_H_

#include <grpcpp/support/server_interceptor.h>

namespace evo::service {

class MalformedRequestInterceptorFactory
    : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  grpc::experimental::Interceptor* CreateServerInterceptor(
      grpc::experimental::ServerRpcInfo* info) override;
};

}  // namespace evo::service

#endif  // EVO_SERVER_SERVICE_MALFORMED_REQUEST_H_
