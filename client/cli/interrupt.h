// Ctrl-C (SIGINT) for evo.
//
// BlockInterrupts() runs first thing in main, before any thread exists, so
// every thread (gRPC's included) inherits a signal mask without SIGINT; then
// StartInterruptThread() waits for SIGINT on a thread of its own (sigwait, so
// nothing runs in a signal handler). By default a Ctrl-C ends evo at once with
// exit code 130. While a CatchInterrupts object lives, the first Ctrl-C
// instead cancels the calls made with `canceller` and lets the command finish
// (evolve/watch use it to detach cleanly); a second one ends evo at once.
#ifndef EVO_CLIENT_CLI_INTERRUPT_H_
#define EVO_CLIENT_CLI_INTERRUPT_H_

#include "client/evo_client.h"

namespace evo::cli {

void BlockInterrupts();
void StartInterruptThread(client::CallCanceller* canceller);

// True once a caught Ctrl-C has cancelled the calls.
bool Interrupted();

class CatchInterrupts {
 public:
  CatchInterrupts();
  ~CatchInterrupts();
  CatchInterrupts(const CatchInterrupts&) = delete;
  CatchInterrupts& operator=(const CatchInterrupts&) = delete;
};

}  // namespace evo::cli

#endif  // EVO_CLIENT_CLI_INTERRUPT_H_
