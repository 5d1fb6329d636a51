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

namespace
{
  // A handler with two subsections at the top and two entries in one.
  void declare_example(dealii::ParameterHandler &prm)
  {
    prm.declare_entry("Study type", "single cell", dealii::Patterns::Anything());
    prm.enter_subsection("Output");
    prm.declare_entry("Output interval", "1", dealii::Patterns::Double(0));
    prm.declare_entry("Output format", "vtu", dealii::Patterns::Anything());
    prm.leave_subsection();
    prm.enter_subsection("Time stepping");
    prm.declare_entry("End time", "1", dealii::Patterns::Double(0));
    prm.leave_subsection();
  }

  // The message of the InputError that reading @p text into the example
  // handler raises ("" if none).
  std::string refusal(const std::string &name, const std::string &text)
  {
    dealii::ParameterHandler prm;
    declare_example(prm);
    try
      {
        const myocem::ParameterFile file(write_prm(name, text));
        file.parse_into(prm);
      }
    catch (const myocem::InputError &e)
      {
        return e.what();
      }
    return "";
  }
} // namespace

TEST(ParameterFile, MisspelledSubsectionNamesThePathTheSubsectionsThereAndTheClosest)
{
  const std::string message = refusal("d.prm", "set Study type = x\n\nsubsection Outptu\nend\n");
  EXPECT_EQ(message, testing::TempDir() + "d.prm:3: no subsection 'Outptu' in the top level; did you mean "
                                          "'Output'? the subsections here are: 'Output', 'Time stepping'");
  const std::string inner = refusal("e.prm", "subsection Output\n  subsection Deep\n  end\nend\n");
  EXPECT_EQ(inner, testing::TempDir() + "e.prm:2: no subsection 'Deep' in subsection 'Output'; "
                                        "there are no subsections here");
}

TEST(ParameterFile, MisspelledEntrySuggestsTheClosestDeclaredName)
{
  const std::string message = refusal("f.prm", "subsection Output\n  set output intervall = 2\nend\n");
  EXPECT_NE(message.find("f.prm:2: no entry 'output intervall' in subsection 'Output'; did you mean "
                         "'Output interval'? the entries here are: 'Output format', 'Output interval'"),
            std::string::npos)
    << message;
  // Nothing near enough: no guess, the entries only.
  const std::string far = refusal("g.prm", "subsection Time stepping\n  set Scheme = heun\nend\n");
  EXPECT_EQ(far.find("did you mean"), std::string::npos) << far;
  EXPECT_NE(far.find("the entries here are: 'End time'"), std::string::npos) << far;
}

TEST(ParameterFile, UnbalancedSubsectionsNameTheLineThatOpenedThem)
{
  const std::string open = refusal("h.prm", "subsection Output\n  set Output interval = 2\n"
                                            "subsection Time stepping\nend\n");
  EXPECT_EQ(open, testing::TempDir() + "h.prm:1: subsection 'Output' opened on line 1 is never closed "
                                       "(no 'end' for it before the end of the file)");
  const std::string stray = refusal("i.prm", "subsection Output\nend\n\nend\n");
  EXPECT_EQ(stray, testing::TempDir() + "i.prm:4: 'end' without a subsection to close");
}

TEST(ParameterFile, UpperCaseKeywordsAreReadAsDealIIReadsThem)
{
  EXPECT_EQ(refusal("j.prm", "SUBSECTION Time stepping\n  SET End time = 3\nEND\n"), "");
  EXPECT_NE(refusal("k.prm", "SUBSECTION Time steping\nEND\n").find("k.prm:1: no subsection 'Time steping'"),
            std::string::npos);
}

TEST(ParameterFile, AMegabyteLineIsRefusedByNameAndLine)
{
  // A value of a million characters is refused by its length before deal.II
  // sees it (its list patterns take time quadratic in the length); a long
  // name is not declared.
  const std::string value = refusal("l.prm", "subsection Time stepping\n  set End time = " +
                                                std::string(1000000, '7') + "\nend\n");
  EXPECT_EQ(value, testing::TempDir() + "l.prm:2: the value of entry 'Time stepping/End time' has 1000000 "
                                        "characters; at most 65536 are read");
  const std::string name = refusal("m.prm", "set " + std::string(1000000, 'x') + " = 1\n");
  EXPECT_EQ(name.rfind(testing::TempDir() + "m.prm:1: no entry 'xxx", 0), 0u) << name.substr(0, 200);
}

TEST(ParameterFile, DealIIsMessageAboutALongValueIsRelocatedWithoutARegularExpression)
{
  // deal.II's message quotes the whole value; it becomes FILE:LINE: ... by
  // plain string operations (a regular expression overflowed its stack on
  // such messages).
  const std::string long_value(60000, '7');
  const std::string message =
    refusal("n.prm", "subsection Time stepping\n  set End time = x" + long_value + "\nend\n");
  EXPECT_EQ(message.rfind(testing::TempDir() + "n.prm:2: The entry value x777", 0), 0u) << message.substr(0, 200);
  EXPECT_NE(message.find("End time"), std::string::npos);
}
