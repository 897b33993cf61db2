#include "tests/service/evod_process.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <stdlib.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <thread>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "gtest/gtest.h"

namespace evo::testing {
namespace {

constexpr char kReady[] = "evod listening on ";
constexpr char kWebReady[] = "evod web on ";
constexpr char kMetricsReady[] = "evod metrics on ";
constexpr int kStartTimeoutMs = 30000;

std::vector<char*> Argv(std::vector<std::string>& args) {
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  return argv;
}

// Reads one line from fd within the timeout (the child's first line).
absl::StatusOr<std::string> ReadLine(int fd, int timeout_ms) {
  std::string line;
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  while (line.empty() || line.back() != '\n') {
    const int left =
        static_cast<int>(std::chrono::duration_cast<std::chrono::milliseconds>(
                             deadline - std::chrono::steady_clock::now())
                             .count());
    if (left <= 0)
      return absl::DeadlineExceededError("evod did not start in time");
    pollfd p{fd, POLLIN, 0};
    if (poll(&p, 1, left) <= 0) continue;
    char c;
    const ssize_t n = read(fd, &c, 1);
    if (n <= 0)
      return absl::UnavailableError(absl::StrCat("evod exited early: ", line));
    line.push_back(c);
  }
  line.pop_back();
  return line;
}

// Drains everything from fd until EOF (used for command output).
std::string ReadAll(int fd) {
  std::string out;
  char buffer[4096];
  for (;;) {
    const ssize_t n = read(fd, buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    out.append(buffer, static_cast<size_t>(n));
  }
  return out;
}

}  // namespace

std::string MakeTempDir() {
  static std::atomic<int> counter{0};
  std::string pattern = absl::StrCat(::testing::TempDir(), "evo-test-",
                                     getpid(), "-", counter++, "-XXXXXX");
  char* made = mkdtemp(pattern.data());
  EXPECT_NE(made, nullptr) << std::strerror(errno);
  return pattern;
}

std::string EvodPath() { return EVOD_PATH; }

absl::StatusOr<EvodProcess> EvodProcess::Start(const std::string& db_path,
                                               int workers,
                                               std::vector<std::string> extra,
                                               Auth auth) {
  std::vector<std::string> args = {
      EvodPath(),           "--db",        db_path,
      "--listen",           "127.0.0.1:0", "--workers",
      absl::StrCat(workers)};
  if (auth == Auth::kInsecureNoAuth) args.push_back("--insecure-no-auth");
  args.insert(args.end(), extra.begin(), extra.end());
  return Launch(std::move(args));
}

absl::StatusOr<EvodProcess> EvodProcess::StartEvaluator(
    int workers, std::vector<std::string> extra, Auth auth,
    const std::string& listen) {
  std::vector<std::string> args = {EvodPath(),  "evaluator",
                                   "--listen",  listen,
                                   "--workers", absl::StrCat(workers)};
  if (auth == Auth::kInsecureNoAuth) args.push_back("--insecure-no-auth");
  args.insert(args.end(), extra.begin(), extra.end());
  return Launch(std::move(args));
}

absl::StatusOr<EvodProcess> EvodProcess::Launch(std::vector<std::string> args) {
  int out[2];
  if (pipe(out) != 0) return absl::InternalError("pipe failed");
  const pid_t pid = fork();
  if (pid < 0) return absl::InternalError("fork failed");
  if (pid == 0) {
    dup2(out[1], STDOUT_FILENO);
    close(out[0]);
    close(out[1]);
    std::vector<char*> argv = Argv(args);
    execv(argv[0], argv.data());
    _exit(127);
  }
  close(out[1]);
  absl::StatusOr<std::string> line = ReadLine(out[0], kStartTimeoutMs);
  EvodProcess process;
  process.pid_ = pid;
  if (line.ok() && absl::StartsWith(*line, kMetricsReady)) {
    process.metrics_url_ = line->substr(sizeof kMetricsReady - 1);
    line = ReadLine(out[0], kStartTimeoutMs);
  }
  if (line.ok() && absl::StartsWith(*line, kWebReady)) {
    process.web_url_ = line->substr(sizeof kWebReady - 1);
    const size_t scheme_end = process.web_url_.find("://");
    process.web_address_ = process.web_url_.substr(
        scheme_end == std::string::npos ? 0 : scheme_end + 3);
    if (absl::EndsWith(process.web_address_, "/")) {
      process.web_address_.pop_back();
    }
    line = ReadLine(out[0], kStartTimeoutMs);
  }
  if (!line.ok() || !absl::StartsWith(*line, kReady)) {
    process.Kill();
    close(out[0]);
    return line.ok() ? absl::InternalError(
                           absl::StrCat("unexpected first line: ", *line))
                     : line.status();
  }
  process.address_ = line->substr(sizeof kReady - 1);
  // Keep draining stdout in the background so the child never blocks on it.
  const int fd = out[0];
  std::thread([fd] {
    ReadAll(fd);
    close(fd);
  }).detach();
  return process;
}

EvodProcess::EvodProcess(EvodProcess&& other) noexcept
    : pid_(other.pid_),
      address_(std::move(other.address_)),
      web_url_(std::move(other.web_url_)),
      web_address_(std::move(other.web_address_)),
      metrics_url_(std::move(other.metrics_url_)) {
  other.pid_ = -1;
}

EvodProcess& EvodProcess::operator=(EvodProcess&& other) noexcept {
  if (this != &other) {
    if (pid_ > 0) Stop();
    pid_ = other.pid_;
    address_ = std::move(other.address_);
    web_url_ = std::move(other.web_url_);
    metrics_url_ = std::move(other.metrics_url_);
    web_address_ = std::move(other.web_address_);
    other.pid_ = -1;
  }
  return *this;
}

EvodProcess::~EvodProcess() {
  if (pid_ > 0) Stop();
}

int EvodProcess::Stop() {
  if (pid_ <= 0) return -1;
  kill(pid_, SIGTERM);
  kill(pid_, SIGCONT);  // a Pause()d one handles it only when running
  int status = 0;
  waitpid(pid_, &status, 0);
  pid_ = -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

void EvodProcess::Pause() {
  if (pid_ > 0) kill(pid_, SIGSTOP);
}

void EvodProcess::Resume() {
  if (pid_ > 0) kill(pid_, SIGCONT);
}

void EvodProcess::Kill() {
  if (pid_ <= 0) return;
  kill(pid_, SIGKILL);
  int status = 0;
  waitpid(pid_, &status, 0);
  pid_ = -1;
}

CommandResult RunCommand(const std::vector<std::string>& command,
                         const std::string& stdin_text) {
  int out[2], err[2], in[2];
  CommandResult result;
  if (pipe(out) != 0 || pipe(err) != 0 || pipe(in) != 0) return result;
  std::vector<std::string> args = command;
  const pid_t pid = fork();
  if (pid == 0) {
    dup2(in[0], STDIN_FILENO);
    dup2(out[1], STDOUT_FILENO);
    dup2(err[1], STDERR_FILENO);
    for (int fd : {in[0], in[1], out[0], out[1], err[0], err[1]}) close(fd);
    std::vector<char*> argv = Argv(args);
    execv(argv[0], argv.data());
    _exit(127);
  }
  close(in[0]);
  close(out[1]);
  close(err[1]);
  if (!stdin_text.empty()) {
    (void)!write(in[1], stdin_text.data(), stdin_text.size());
  }
  close(in[1]);
  std::thread drain_err([&] { result.err = ReadAll(err[0]); });
  result.out = ReadAll(out[0]);
  drain_err.join();
  close(out[0]);
  close(err[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  result.exit_code =
      WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return result;
}

CommandResult MakeSelfSignedCertificate(const std::string& cert,
                                        const std::string& key) {
  return RunCommand({"/usr/bin/openssl", "req", "-x509", "-newkey", "rsa:2048",
                     "-nodes", "-subj", "/CN=localhost", "-addext",
                     "subjectAltName=DNS:localhost,IP:127.0.0.1", "-days", "1",
                     "-keyout", key, "-out", cert});
}

}  // namespace evo::testing
