// The executable as a user meets it: parameters printed and read back, an
// output directory that is never silently overwritten.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <iostream>
#include <unistd.h>
#include <string>
#include <utility>
#include <vector>

namespace fs = std::filesystem;

namespace
{
  // Runs myocem; its messages are shown when the exit status is not @p expected.
  int run(const std::string &arguments, const int expected = 0)
  {
    const std::string log    = testing::TempDir() + "myocem_application_" + std::to_string(getpid()) + ".log";
    const int         status = std::system((std::string(MYOCEM_BINARY) + " " + arguments + " > " + log + " 2>&1").c_str());
    const int         code   = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    if (code != expected)
      {
        std::ifstream in(log);
        std::cerr << "myocem " << arguments << " exited with " << code << ":\n" << in.rdbuf() << std::endl;
      }
    return code;
  }

  // Writes `myocem --print-parameters STUDY` to @p path; the status of the command.
  int print_parameters(const std::string &study, const std::string &path)
  {
    const int status =
      std::system((std::string(MYOCEM_BINARY) + " --print-parameters " + study + " > " + path + " 2> /dev/null").c_str());
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }

  std::string scratch(const std::string &name)
  {
    // Unique per process: test suites of two build trees may run at once.
    const fs::path p =
      fs::path(testing::TempDir()) / ("myocem_application_" + std::to_string(getpid()) + "_" + name);
    fs::remove_all(p);
    return p.string();
  }
} // namespace

TEST(Application, PrintedParametersAreAcceptedBack)
{
  const std::string dir = scratch("print");
  fs::create_directories(dir);
  ASSERT_EQ(print_parameters("", dir + "/all.prm"), 0);
  ASSERT_GT(fs::file_size(dir + "/all.prm"), 1000u); // the whole listing, with documentation
  // Shorten the run; everything else as printed.
  std::ofstream(dir + "/all.prm", std::ios::app)
    << "subsection Time stepping\n  set End time = 20\nend\n";
  EXPECT_EQ(run(dir + "/all.prm -o " + dir + "/out"), 0);
  EXPECT_TRUE(fs::exists(dir + "/out/summary.json"));
  EXPECT_TRUE(fs::exists(dir + "/out/timeseries.csv"));
  EXPECT_TRUE(fs::exists(dir + "/out/used_parameters.prm"));
  // The parameters as used are themselves a valid input.
  EXPECT_EQ(run(dir + "/out/used_parameters.prm -o " + dir + "/again"), 0);
}

TEST(Application, PrintedParametersOfEveryStudyAreAcceptedBack)
{
  // Each study's complete parameter listing, with a shorter run appended.
  const std::vector<std::pair<std::string, std::string>> studies{
    {"half sarcomere", "subsection Time stepping\n  set End time = 20\nend\n"},
    {"fibers", "subsection Fibers\n  set Length = 0.5\nend\nsubsection Time stepping\n  set End time = 2\nend\n"
               "subsection Fibers\n  set Probe positions = 0.7, 0.9\nend\n"}};
  for (const auto &[study, shorter] : studies)
    {
      const std::string dir = scratch("print_" + study.substr(0, study.find(' ')));
      fs::create_directories(dir);
      ASSERT_EQ(print_parameters(study, dir + "/all.prm"), 0) << study;
      std::ifstream     listing(dir + "/all.prm");
      const std::string text((std::istreambuf_iterator<char>(listing)), std::istreambuf_iterator<char>());
      ASSERT_NE(text.find("set Study type"), std::string::npos) << study;
      ASSERT_NE(text.find("= " + study), std::string::npos) << study;
      std::ofstream(dir + "/all.prm", std::ios::app) << shorter;
      EXPECT_EQ(run(dir + "/all.prm -o " + dir + "/out"), 0) << study;
      EXPECT_TRUE(fs::exists(dir + "/out/summary.json")) << study;
    }
}

TEST(Application, AnEarlierRunIsOnlyReplacedWithOverwrite)
{
  const std::string dir = scratch("overwrite");
  fs::create_directories(dir);
  std::ofstream(dir + "/a.prm") << "subsection Time stepping\n  set End time = 20\nend\n";
  ASSERT_EQ(run(dir + "/a.prm -o " + dir + "/out"), 0);
  std::ofstream(dir + "/out/stale.vtu") << "old";
  EXPECT_EQ(run(dir + "/a.prm -o " + dir + "/out", 2), 2);
  EXPECT_TRUE(fs::exists(dir + "/out/stale.vtu"));
  EXPECT_EQ(run(dir + "/a.prm -o " + dir + "/out --overwrite"), 0);
  EXPECT_FALSE(fs::exists(dir + "/out/stale.vtu"));
  // A directory with other files in it is never cleared.
  fs::create_directories(dir + "/foreign");
  std::ofstream(dir + "/foreign/keep.txt") << "mine";
  EXPECT_EQ(run(dir + "/a.prm -o " + dir + "/foreign --overwrite", 2), 2);
  EXPECT_TRUE(fs::exists(dir + "/foreign/keep.txt"));
}

TEST(Application, DefaultOutputDirectoryIsNamedAfterThePrmFile)
{
  const std::string dir = scratch("default");
  fs::create_directories(dir);
  std::ofstream(dir + "/my_study.prm") << "subsection Time stepping\n  set End time = 20\nend\n";
  ASSERT_EQ(std::system(("cd " + dir + " && " + MYOCEM_BINARY + " my_study.prm > /dev/null").c_str()), 0);
  EXPECT_TRUE(fs::exists(dir + "/output/my_study/summary.json"));
}

TEST(Application, CheckReadsTheInputAndWritesNothing)
{
  const std::string dir = scratch("check");
  fs::create_directories(dir);
  std::ofstream(dir + "/a.prm") << "subsection Time stepping\n  set End time = 20\nend\n";
  EXPECT_EQ(run("--check " + dir + "/a.prm -o " + dir + "/out"), 0);
  EXPECT_FALSE(fs::exists(dir + "/out"));
  std::ofstream(dir + "/b.prm") << "subsection Time stepping\n  set End tiem = 20\nend\n";
  EXPECT_EQ(run("--check " + dir + "/b.prm", 2), 2);
}

TEST(Application, UnknownOptionAndMissingFileAreInputErrors)
{
  EXPECT_EQ(run("--frobnicate x.prm", 2), 2);
  EXPECT_EQ(run("/nonexistent/x.prm", 2), 2);
}
