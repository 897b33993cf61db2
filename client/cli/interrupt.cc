#include "client/cli/interrupt.h"

#include <pthread.h>
#include <signal.h>

#include <atomic>
#include <cstdlib>
#include <thread>

#include "client/cli/output.h"

namespace evo::cli {
namespace {

std::atomic<bool> catching{false};
std::atomic<bool> interrupted{false};

sigset_t InterruptSet() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  return set;
}

void WaitForInterrupts(client::CallCanceller* canceller) {
  const sigset_t set = InterruptSet();
  for (;;) {
    int signal = 0;
    if (sigwait(&set, &signal) != 0) continue;
    if (catching.load() && !interrupted.exchange(true)) {
      canceller->Cancel();
      continue;
    }
    std::_Exit(kExitInterrupted);
  }
}

}  // namespace

void BlockInterrupts() {
  const sigset_t set = InterruptSet();
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
}

void StartInterruptThread(client::CallCanceller* canceller) {
  std::thread(WaitForInterrupts, canceller).detach();
}

bool Interrupted() { return interrupted.load(); }

CatchInterrupts::CatchInterrupts() { catching.store(true); }
CatchInterrupts::~CatchInterrupts() { catching.store(false); }

}  // namespace evo::cli
