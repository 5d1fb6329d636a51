#include <myocem/base/input_error.h>
#include <myocem/base/parameter_file.h>

#include <deal.II/base/parameter_handler.h>

#include <gtest/gtest.h>

#include <fstream>

namespace
{
  std::string write_prm(const std::string &name, const std::string &text)
  {
    const std::string path = testing::TempDir() + name;
    std::ofstream(path) << text;
    return path;
  }
} // namespace

TEST(ParameterFile, FindsLinesOfEntriesInNestedSubsections)
{
  const auto path = write_prm("a.prm", "# comment\nset Study type = single   cell\n"
                                       "subsection Time  stepping\n  set End time = 5 # ms\n"
                                       "  subsection Inner\n    set Deep = \\\n 3\n  end\nend\n");
  const myocem::ParameterFile file(path);
  EXPECT_EQ(file.line_of("Study type"), 2u);
  EXPECT_EQ(file.top_level_value("Study type", ""), "single cell");
  EXPECT_EQ(file.line_of("Time stepping/End time"), 4u);
  EXPECT_EQ(file.line_of("Time stepping/Inner/Deep"), 6u);
  EXPECT_EQ(file.line_of("Time stepping/Nothing"), 0u);
  EXPECT_EQ(file.where("Time stepping/End time"), path + ":4: ");
}

TEST(ParameterFile, MisspelledEntryNamesFileLineAndEntry)
{
  const auto path = write_prm("b.prm", "subsection S\n  set Amplitdue = 3\nend\n");
  dealii::ParameterHandler prm;
  prm.enter_subsection("S");
  prm.declare_entry("Amplitude", "1", dealii::Patterns::Double());
  prm.leave_subsection();
  const myocem::ParameterFile file(path);
  try
    {
      file.parse_into(prm);
      FAIL() << "no error";
    }
  catch (const myocem::InputError &e)
    {
      const std::string message = e.what();
      EXPECT_EQ(message.rfind(path + ":2: ", 0), 0u) << message;
      EXPECT_NE(message.find("Amplitdue"), std::string::npos) << message;
    }
}

TEST(ParameterFile, RelativePathsAreRelativeToTheFile)
{
  const myocem::ParameterFile file(write_prm("c.prm", ""));
  EXPECT_EQ(file.resolve_path("/abs/x.txt"), "/abs/x.txt");
  EXPECT_EQ(file.resolve_path("sub/x.txt"), file.directory() + "/sub/x.txt");
}

TEST(ParameterFile, MissingFileIsAnInputError)
{
  EXPECT_THROW(myocem::ParameterFile("/nonexistent/x.prm"), myocem::InputError);
}
