// One call of a gRPC method by its path, with an already encoded request,
// through a grpc::GenericStub: the gateway's way of calling evo.v1 without
// knowing its types. Unary and server-streaming methods alike: the request is
// written once (and the sending side closed), then the responses are read
// until the call ends.
//
// The call has its own CompletionQueue, polled by Next() with a deadline, so a
// caller can check between polls whether to give up (its HTTP client left, the
// gateway stops) and Cancel(). Destroying a call cancels it if it is still
// running and waits for gRPC to finish with it (promptly after a cancel).
//
// Not thread-safe: one thread at a time (the HTTP worker serving it).
#ifndef EVO_SERVER_WEB_GENERIC_CALL_H_
#define EVO_SERVER_WEB_GENERIC_CALL_H_

#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>

#include <chrono>
#include <memory>
#include <string>

namespace evo::web {

class GenericCall {
 public:
  enum class Event {
    kMessage,   // a response message was read
    kFinished,  // the call ended; status() says how
    kTimeout,   // nothing happened within the wait
  };

  // Starts `method_path` ("/evo.v1.Evo/GetPopulation") on `stub` (which must
  // outlive the call) with the binary `request`; `authorization`, when not
  // empty, is sent as the metadata "authorization" (it must be printable
  // ASCII).
  GenericCall(grpc::GenericStub* stub, const std::string& method_path,
              const std::string& request, const std::string& authorization);
  GenericCall(const GenericCall&) = delete;
  GenericCall& operator=(const GenericCall&) = delete;
  ~GenericCall();

  // Waits at most `wait` for the next response message (into *message) or the
  // end of the call. After kFinished every call returns kFinished.
  Event Next(std::chrono::milliseconds wait, std::string* message);

  // Asks gRPC to cancel the call; Next() then soon reports kFinished
  // (CANCELLED unless it had already ended).
  void Cancel();

  bool finished() const { return finished_; }
  // How the call ended; meaningful once finished().
  const grpc::Status& status() const { return status_; }

 private:
  enum class Op { kNone, kStart, kWrite, kRead, kFinish };

  // Handles the completion of the pending operation and starts the next one.
  // Returns true when it read a message (into *message).
  bool OnCompletion(bool ok, std::string* message);
  void StartFinish();
  void* Tag() { return this; }  // one operation at a time, so one tag

  grpc::ClientContext context_;
  grpc::CompletionQueue queue_;
  std::unique_ptr<grpc::GenericClientAsyncReaderWriter> stream_;
  grpc::ByteBuffer request_;
  grpc::ByteBuffer response_;
  Op pending_ = Op::kNone;
  bool finished_ = false;
  grpc::Status status_;
};

}  // namespace evo::web

#endif  // EVO_SERVER_WEB_GENERIC_CALL_H_
