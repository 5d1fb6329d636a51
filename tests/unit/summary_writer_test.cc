#include <myocem/io/summary_writer.h>

#include <gtest/gtest.h>

#include <cmath>

using myocem::io::json_number;
using myocem::io::SummaryWriter;

TEST(SummaryWriter, NumbersReadBackExactly)
{
  for (double v : {0.1, 1.0 / 3.0, 35.123456789012345, -1e-300, 6.02214076e23})
    EXPECT_EQ(std::strtod(json_number(v).c_str(), nullptr), v) << json_number(v);
}

TEST(SummaryWriter, UnmeasuredFiguresAreNullAndCounted)
{
  SummaryWriter s;
  s.add("measured", 1.5);
  s.add("failed", std::nan(""));
  s.add("series", std::vector<double>{1.0, INFINITY});
  s.add_text("model", "shorten");
  const std::string json = s.to_json();
  EXPECT_NE(json.find("\"measured\": 1.5"), std::string::npos) << json;
  EXPECT_NE(json.find("\"failed\": null"), std::string::npos) << json;
  EXPECT_NE(json.find("\"series\": [1, null]"), std::string::npos) << json;
  EXPECT_NE(json.find("\"model\": \"shorten\""), std::string::npos) << json;
  EXPECT_EQ(s.missing(), (std::vector<std::string>{"failed", "series"}));
}
