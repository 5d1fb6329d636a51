#include <myocem/io/plot.h>
#include <myocem/io/timeseries_writer.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <unistd.h>

namespace fs = std::filesystem;

TEST(Plot, WritesTheScriptAndAPngWithContent)
{
  const fs::path dir = fs::path(testing::TempDir()) / ("myocem_plot_" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  {
    myocem::io::TimeseriesWriter csv((dir / "timeseries.csv").string(), {"time_ms", "Vm_mV", "A2_uM"});
    for (int i = 0; i <= 100; ++i)
      csv.add_row({0.1 * i, -80 + 100 * std::exp(-0.1 * i), 0.2 + 0.01 * i});
    csv.close();
  }
  const bool made = myocem::io::write_plot((dir / "timeseries.csv").string(), "timeseries", "test",
                                           "time (ms)", {{"Vm (mV)", {"Vm_mV"}}, {"A2", {"A2_uM"}}}, nullptr);
  ASSERT_TRUE(fs::exists(dir / "timeseries.gp"));
  if (std::system("command -v gnuplot > /dev/null 2>&1") != 0)
    GTEST_SKIP() << "gnuplot is not installed";
  ASSERT_TRUE(made);
  std::ifstream png(dir / "timeseries.png", std::ios::binary);
  char          magic[8] = {};
  png.read(magic, 8);
  EXPECT_EQ(std::string(magic + 1, 3), "PNG");
  EXPECT_GT(fs::file_size(dir / "timeseries.png"), 5000u); // axes, labels and two curves
}
