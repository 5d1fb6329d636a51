// Running the myocem executable on a .prm from a unit test, and reading a
// figure of its summary.json: the helpers of the tests that check a whole
// study (step retries, state files, the PMR reference figures).
#ifndef MYOCEM_TESTS_UNIT_STUDY_RUN_H
#define MYOCEM_TESTS_UNIT_STUDY_RUN_H

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <unistd.h>

namespace study_run
{
  namespace fs = std::filesystem;

  inline std::string read_text(const fs::path &file)
  {
    std::ifstream     in(file);
    std::stringstream text;
    text << in.rdbuf();
    return text.str();
  }

  /// The number of @p key in the summary.json @p file; NaN if it is not
  /// there or null.
  inline double summary_number(const fs::path &file, const std::string &key)
  {
    std::smatch       m;
    const std::string s = read_text(file);
    if (!std::regex_search(s, m, std::regex("\"" + key + "\": ([-0-9.eE+]+)")))
      return std::nan("");
    return std::stod(m[1]);
  }

  /// A fresh directory of this test process under the test's temporary one.
  inline fs::path fresh_directory(const std::string &name)
  {
    const fs::path dir = fs::path(testing::TempDir()) / ("myocem_" + name + "_" + std::to_string(getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    return dir;
  }

  struct StudyRun
  {
    int         status; ///< myocem's exit status; -1 if it did not exit
    fs::path    out;    ///< its output directory
    std::string log;    ///< stdout and stderr
  };

  /// Writes @p prm as study.prm into fresh_directory(@p name) and runs
  /// myocem on it, output into out/ there.
  inline StudyRun run(const std::string &name, const std::string &prm)
  {
    const fs::path dir = fresh_directory(name);
    std::ofstream(dir / "study.prm") << prm;
    const std::string command = std::string(MYOCEM_BINARY) + " " + (dir / "study.prm").string() + " -o " +
                                (dir / "out").string() + " > " + (dir / "log").string() + " 2>&1";
    const int status = std::system(command.c_str());
    return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, dir / "out", read_text(dir / "log")};
  }
} // namespace study_run

#endif
