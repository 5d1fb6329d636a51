#include <myocem/base/input_error.h>
#include <myocem/io/summary_writer.h>
#include <myocem/io/timeseries_writer.h>

#include <cstdio>
#include <filesystem>

namespace myocem::io
{
  TimeseriesWriter::TimeseriesWriter(const std::string &path, const std::vector<std::string> &columns)
  {
    open(path, columns);
  }

  TimeseriesWriter::~TimeseriesWriter()
  {
    // A writer that was not closed belongs to a run that failed: its
    // temporary file is left for inspection under the .tmp name only.
    if (out.is_open())
      out.close();
  }

  void TimeseriesWriter::open(const std::string &p, const std::vector<std::string> &c)
  {
    path    = p;
    columns = c;
    out.open(path + ".tmp");
    if (!out)
      throw RunError("cannot write '" + path + ".tmp'");
    for (std::size_t i = 0; i < columns.size(); ++i)
      out << (i ? "," : "") << columns[i];
    out << '\n';
  }

  void TimeseriesWriter::add_row(const std::vector<double> &values)
  {
    if (values.size() != columns.size())
      throw RunError("timeseries row with " + std::to_string(values.size()) + " values for " +
                     std::to_string(columns.size()) + " columns");
    char buffer[32];
    for (std::size_t i = 0; i < values.size(); ++i)
      {
        std::snprintf(buffer, sizeof(buffer), "%.10g", values[i]);
        out << (i ? "," : "") << buffer;
      }
    out << '\n';
  }

  std::size_t TimeseriesWriter::flush()
  {
    out.flush();
    return static_cast<std::size_t>(out.tellp());
  }

  void TimeseriesWriter::reopen(const std::string &p, const std::vector<std::string> &c, const std::size_t bytes)
  {
    path    = p;
    columns = c;
    // A run stopped after its series was complete, before its summary, goes
    // on from its last checkpoint like any other (OutputDirectory refuses the
    // restart of a finished run): the series is made temporary again.
    if (!std::filesystem::exists(path + ".tmp") && std::filesystem::exists(path))
      std::filesystem::rename(path, path + ".tmp");
    std::error_code ec;
    if (std::filesystem::file_size(path + ".tmp", ec) < bytes || ec)
      throw InputError("'" + path + ".tmp' is shorter than at the checkpoint; cannot restart");
    std::filesystem::resize_file(path + ".tmp", bytes);
    out.open(path + ".tmp", std::ios::app);
    if (!out)
      throw RunError("cannot write '" + path + ".tmp'");
  }

  void TimeseriesWriter::close()
  {
    if (!out.is_open())
      return;
    out.close();
    if (!out)
      throw RunError("cannot write '" + path + "'");
    std::filesystem::rename(path + ".tmp", path);
  }
} // namespace myocem::io
