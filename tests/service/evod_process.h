// A real evod process for integration tests: started on a free loopback port
// with a temporary database, stopped with SIGTERM (or killed with SIGKILL). No
// mocks.
#ifndef EVO_TESTS_SERVICE_EVOD_PROCESS_H_
#define EVO_TESTS_SERVICE_EVOD_PROCESS_H_

#include <sys/types.h>

#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace evo::testing {

// A fresh directory under the test temp dir, removed by nobody (ctest's temp is
// per run); unique per call.
std::string MakeTempDir();

// Whether evod checks API tokens.
enum class Auth {
  kInsecureNoAuth,  // --insecure-no-auth: no tokens (the tests' default)
  kRequired,        // every call needs a token (evod's own default)
};

class EvodProcess {
 public:
  // Starts `evod --db db_path --listen 127.0.0.1:0 --workers workers` (plus
  // --insecure-no-auth for Auth::kInsecureNoAuth, plus `extra` flags) and
  // waits for its "evod listening on HOST:PORT" line (after the "evod metrics
  // on URL" line when `extra` has --metrics, and the "evod web on URL" line
  // when it has --http).
  static absl::StatusOr<EvodProcess> Start(const std::string& db_path,
                                           int workers,
                                           std::vector<std::string> extra = {},
                                           Auth auth = Auth::kInsecureNoAuth);
  // Starts `evod evaluator --listen LISTEN --workers workers` (plus
  // --insecure-no-auth for Auth::kInsecureNoAuth, plus `extra` flags) and
  // waits for its "evod listening on" line (after "evod metrics on" with
  // --metrics). `listen` is 127.0.0.1:0 unless given (to restart one on its
  // old port).
  static absl::StatusOr<EvodProcess> StartEvaluator(
      int workers, std::vector<std::string> extra = {},
      Auth auth = Auth::kInsecureNoAuth,
      const std::string& listen = "127.0.0.1:0");
  EvodProcess(EvodProcess&& other) noexcept;
  EvodProcess& operator=(EvodProcess&& other) noexcept;
  ~EvodProcess();  // Stop()s if still running.

  const std::string& address() const { return address_; }
  // With --http: the URL of the "evod web on" line ("http://127.0.0.1:PORT/")
  // and its HOST:PORT; empty otherwise.
  const std::string& web_url() const { return web_url_; }
  const std::string& web_address() const { return web_address_; }
  // With --metrics: the URL of the "evod metrics on" line
  // ("http://127.0.0.1:PORT/metrics"); empty otherwise.
  const std::string& metrics_url() const { return metrics_url_; }
  pid_t pid() const { return pid_; }

  // SIGTERM and wait; returns the exit status (0 for a clean shutdown).
  int Stop();
  // SIGSTOP / SIGCONT: a process that holds its connections but answers
  // nothing (a hung machine), and its recovery.
  void Pause();
  void Resume();
  // SIGKILL and wait.
  void Kill();

 private:
  EvodProcess() = default;
  // Runs `args` (args[0] the evod binary) and waits for its ready line.
  static absl::StatusOr<EvodProcess> Launch(std::vector<std::string> args);
  pid_t pid_ = -1;
  std::string address_;
  std::string web_url_;
  std::string web_address_;
  std::string metrics_url_;
};

// The evod binary under test (set by CMake).
std::string EvodPath();

// Runs a command (argv[0] is the program path) with stdout and stderr captured.
struct CommandResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};
CommandResult RunCommand(const std::vector<std::string>& argv,
                         const std::string& stdin_text = "");

// Makes a self-signed certificate for localhost and 127.0.0.1 (valid one day)
// with openssl, as `cert` and `key` (PEM files); the command's result.
CommandResult MakeSelfSignedCertificate(const std::string& cert,
                                        const std::string& key);

}  // namespace evo::testing

#endif  // EVO_TESTS_SERVICE_EVOD_PROCESS_H_
