#include "server/web/generic_call.h"

#include <vector>

namespace evo::web {
namespace {

std::string BytesOf(const grpc::ByteBuffer& buffer) {
  std::vector<grpc::Slice> slices;
  std::string bytes;
  if (!buffer.Dump(&slices).ok()) return bytes;
  bytes.reserve(buffer.Length());
  for (const grpc::Slice& slice : slices) {
    bytes.append(reinterpret_cast<const char*>(slice.begin()), slice.size());
  }
  return bytes;
}

}  // namespace

GenericCall::GenericCall(grpc::GenericStub* stub,
                         const std::string& method_path,
                         const std::string& request,
                         const std::string& authorization) {
  if (!authorization.empty()) {
    context_.AddMetadata("authorization", authorization);
  }
  grpc::Slice slice(request);
  request_ = grpc::ByteBuffer(&slice, 1);
  stream_ = stub->PrepareCall(&context_, method_path, &queue_);
  if (stream_ == nullptr) {
    finished_ = true;
    status_ = grpc::Status(grpc::StatusCode::INTERNAL,
                           "the gateway cannot call " + method_path);
    return;
  }
  pending_ = Op::kStart;
  stream_->StartCall(Tag());
}

GenericCall::~GenericCall() {
  if (!finished_) {
    context_.TryCancel();
    std::string ignored;
    void* tag;
    bool ok;
    while (!finished_ && queue_.Next(&tag, &ok)) OnCompletion(ok, &ignored);
  }
  queue_.Shutdown();
  void* tag;
  bool ok;
  while (queue_.Next(&tag, &ok)) {
  }
}

GenericCall::Event GenericCall::Next(std::chrono::milliseconds wait,
                                     std::string* message) {
  const auto deadline = std::chrono::system_clock::now() + wait;
  while (!finished_) {
    void* tag;
    bool ok;
    switch (queue_.AsyncNext(&tag, &ok, deadline)) {
      case grpc::CompletionQueue::TIMEOUT:
        return Event::kTimeout;
      case grpc::CompletionQueue::SHUTDOWN:
        finished_ = true;
        status_ = grpc::Status(grpc::StatusCode::INTERNAL,
                               "the gateway's completion queue shut down");
        return Event::kFinished;
      case grpc::CompletionQueue::GOT_EVENT:
        if (OnCompletion(ok, message)) return Event::kMessage;
        break;
    }
  }
  return Event::kFinished;
}

void GenericCall::Cancel() {
  if (!finished_) context_.TryCancel();
}

bool GenericCall::OnCompletion(bool ok, std::string* message) {
  switch (pending_) {
    case Op::kStart:
      if (!ok) break;
      pending_ = Op::kWrite;
      stream_->WriteLast(request_, grpc::WriteOptions(), Tag());
      return false;
    case Op::kWrite:
      if (!ok) break;
      pending_ = Op::kRead;
      stream_->Read(&response_, Tag());
      return false;
    case Op::kRead:
      if (!ok) break;
      *message = BytesOf(response_);
      stream_->Read(&response_, Tag());  // the next one, meanwhile
      return true;
    case Op::kFinish:
      pending_ = Op::kNone;
      finished_ = true;
      return false;
    case Op::kNone:
      return false;
  }
  StartFinish();  // an operation failed: the call is over; ask how
  return false;
}

void GenericCall::StartFinish() {
  pending_ = Op::kFinish;
  stream_->Finish(&status_, Tag());
}

}  // namespace evo::web
