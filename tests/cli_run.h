#pragma once
// Running the built spectral_corr CLI as a child process (fork/exec, stderr captured), for every
// test that drives the tool: cli_bad_input_test, determinism_test.
//
// - The binary is SC_BIN_DIR/spectral_corr. Without it (configured with
//   SPECTRAL_CORR_BUILD_APPS=OFF) a CLI test calls SC_REQUIRE_CLI() and is skipped, visibly.
// - A run as another user (RunOptions::as_user, root only: a mode-000 file or a read-only
//   directory means nothing to root) does not execute the build tree's binary: the checkout may
//   sit in a directory that user cannot enter (root's home is mode 700, so is `mktemp -d`). It
//   runs a copy in a world-readable temporary directory instead (unprivileged_cli()); a test
//   that needs it skips, saying why, when even that cannot be arranged.
#include <catch2/catch.hpp>

#include "test_helpers.h"

#include <cerrno>
#include <csignal>
#include <cstring>
#include <fcntl.h>
#include <grp.h>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>
#include <vector>

namespace sc_test {

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kAsan = true;  // ASan reserves terabytes of shadow memory: no RLIMIT_AS under it
#else
constexpr bool kAsan = false;
#endif

constexpr uid_t kNobody = 65534;  ///< the unprivileged user of the runs that need one

/// The CLI in the build tree.
inline std::string cli_path() { return std::string(SC_BIN_DIR) + "/spectral_corr"; }

/// Whether the CLI was built (SPECTRAL_CORR_BUILD_APPS=ON).
inline bool cli_built() { return ::access(cli_path().c_str(), X_OK) == 0; }

struct RunOptions {
  uid_t as_user = 0;       ///< 0: as is; else switch to this id in the child (needs root; runs unprivileged_cli())
  long vmem_kb = 0;        ///< RLIMIT_AS in KiB (ulimit -v); 0 = none; ignored under ASan
  long cpu_seconds = 300;  ///< RLIMIT_CPU: a hang becomes SIGXCPU instead of a stuck ctest
};

struct RunResult {
  bool exited = false;  ///< WIFEXITED
  int code = -1;        ///< WEXITSTATUS when exited
  int signal = 0;       ///< WTERMSIG when killed by a signal
  std::string err;      ///< everything written to stderr
  bool ok() const { return exited && code == 0; }
  std::string describe() const {
    std::ostringstream s;
    if (exited)
      s << "exit " << code;
    else
      s << "killed by signal " << signal << " (" << strsignal(signal) << ")";
    s << ", stderr:\n" << err;
    return s.str();
  }
};

/// Run \p binary with \p args (argv[1..]), stdout to /dev/null, stderr captured through a file.
/// Exit 127: the exec failed; 126: the switch to opt.as_user failed.
inline RunResult run_program(const std::string& binary, const std::vector<std::string>& args,
                             const RunOptions& opt = {}) {
  std::string err_templ = (std::filesystem::temp_directory_path() / "sc_cli_stderr_XXXXXX").string();
  const int err_fd = ::mkstemp(err_templ.data());
  REQUIRE(err_fd >= 0);
  std::vector<std::string> argv_s = {binary};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    ::dup2(err_fd, 2);
    const int null_fd = ::open("/dev/null", O_WRONLY);
    if (null_fd >= 0) ::dup2(null_fd, 1);
    if (opt.vmem_kb > 0 && !kAsan) {
      const rlimit lim{static_cast<rlim_t>(opt.vmem_kb) * 1024, static_cast<rlim_t>(opt.vmem_kb) * 1024};
      ::setrlimit(RLIMIT_AS, &lim);
    }
    const rlimit cpu{static_cast<rlim_t>(opt.cpu_seconds), static_cast<rlim_t>(opt.cpu_seconds)};
    ::setrlimit(RLIMIT_CPU, &cpu);
    // drop root's supplementary groups too, then the group, then the user
    if (opt.as_user != 0 && (::setgroups(0, nullptr) != 0 || ::setgid(opt.as_user) != 0 || ::setuid(opt.as_user) != 0))
      ::_exit(126);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  ::close(err_fd);
  RunResult r;
  r.exited = WIFEXITED(status);
  if (r.exited) r.code = WEXITSTATUS(status);
  if (WIFSIGNALED(status)) r.signal = WTERMSIG(status);
  std::ifstream in(err_templ, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  r.err = s.str();
  ::unlink(err_templ.c_str());
  return r;
}

/// \brief Whether every directory above \p path (and \p path itself when it is a directory)
/// lets other users through (o+x), i.e. whether an unprivileged user can reach it.
/// \return "" when reachable, else the first directory that is not
inline std::string blocked_for_others(const std::filesystem::path& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::path p = fs::absolute(path, ec);
  if (ec) return path.string();
  if (!fs::is_directory(p, ec)) p = p.parent_path();
  for (; !p.empty(); p = p.parent_path()) {
    struct stat st {};
    if (::stat(p.c_str(), &st) != 0) return p.string();
    if (!(st.st_mode & S_IXOTH)) return p.string();
    if (p == p.root_path()) break;
  }
  return "";
}

/// A copy of the CLI that an unprivileged user can execute wherever the checkout lives.
struct UnprivilegedCli {
  std::string path;     ///< the copy; empty when it could not be arranged
  std::string problem;  ///< why not (for the skip message)
};

namespace detail {
struct UnprivilegedCliCopy {
  UnprivilegedCli cli;
  std::filesystem::path dir;
  UnprivilegedCliCopy() {
    namespace fs = std::filesystem;
    std::error_code ec;
    // the binary links the project's library statically and system libraries dynamically
    // (checked with ldd), so a copy of the one file runs anywhere on this machine
    std::string templ = (fs::temp_directory_path(ec) / "sc_cli_copy_XXXXXX").string();
    if (ec || ::mkdtemp(templ.data()) == nullptr) {
      cli.problem = "cannot create a temporary directory for a copy of the CLI";
      return;
    }
    dir = templ;
    ::chmod(dir.c_str(), 0755);
    const fs::path copy = dir / "spectral_corr";
    fs::copy_file(cli_path(), copy, ec);
    if (ec) {
      cli.problem = "cannot copy " + cli_path() + " to " + copy.string() + ": " + ec.message();
      return;
    }
    ::chmod(copy.c_str(), 0755);
    const std::string blocked = blocked_for_others(dir);
    if (!blocked.empty()) {
      cli.problem = "the temporary directory " + dir.string() + " is not reachable by other users (" + blocked +
                    " is not o+x; set TMPDIR to a world-accessible directory)";
      return;
    }
    // probe: the copy must start as the unprivileged user (a noexec /tmp would stop it)
    RunOptions opt;
    opt.as_user = kNobody;
    const RunResult probe = run_program(copy.string(), {"--help"}, opt);
    if (!probe.ok()) {
      cli.problem = "a copy of the CLI in " + dir.string() + " does not run as uid " + std::to_string(kNobody) +
                    " (" + probe.describe() + ")";
      return;
    }
    cli.path = copy.string();
  }
  ~UnprivilegedCliCopy() {
    std::error_code ec;
    if (!dir.empty()) std::filesystem::remove_all(dir, ec);
  }
};
}  // namespace detail

/// The copy, made on first use and removed at exit. Only meaningful as root.
inline const UnprivilegedCli& unprivileged_cli() {
  static const detail::UnprivilegedCliCopy copy;
  return copy.cli;
}

/// \brief Run the CLI with \p args. With opt.as_user set (root only), runs unprivileged_cli()'s
/// copy as that user; the caller has checked that it exists (see can_run_unprivileged).
inline RunResult run_cli(const std::vector<std::string>& args, const RunOptions& opt = {}) {
  if (opt.as_user == 0) return run_program(cli_path(), args, opt);
  const UnprivilegedCli& u = unprivileged_cli();
  INFO(u.problem);
  REQUIRE_FALSE(u.path.empty());
  return run_program(u.path, args, opt);
}

/// \brief "" when the CLI can run as uid kNobody on files in \p work_dir, else the reason.
inline std::string cannot_run_unprivileged(const std::filesystem::path& work_dir) {
  const std::string blocked = blocked_for_others(work_dir);
  if (!blocked.empty())
    return "uid " + std::to_string(kNobody) + " cannot reach " + work_dir.string() + " (" + blocked + " is not o+x)";
  return unprivileged_cli().problem;
}

}  // namespace sc_test

/// Skip the rest of a CLI test case, visibly, when the CLI was not built.
#define SC_REQUIRE_CLI()                                                                             \
  do {                                                                                               \
    if (!sc_test::cli_built())                                                                       \
      SC_SKIP("the CLI " << sc_test::cli_path() << " was not built (SPECTRAL_CORR_BUILD_APPS=OFF?)"); \
  } while (0)
