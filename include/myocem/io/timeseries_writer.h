#ifndef MYOCEM_IO_TIMESERIES_WRITER_H
#define MYOCEM_IO_TIMESERIES_WRITER_H

#include <fstream>
#include <string>
#include <vector>

namespace myocem::io
{
  /**
   * timeseries.csv: a header row whose column names carry their units
   * (time_ms, Vm_mV, ...) and one row per output time. Rows are written to
   * a temporary file that is renamed into place by close(), so that a run
   * that dies leaves no half-written table behind.
   */
  class TimeseriesWriter
  {
  public:
    TimeseriesWriter() = default;
    TimeseriesWriter(const std::string &path, const std::vector<std::string> &columns);
    ~TimeseriesWriter();

    void open(const std::string &path, const std::vector<std::string> &columns);
    void add_row(const std::vector<double> &values);
    void close();

    /// Flushes; returns the bytes written so far (for a checkpoint).
    std::size_t flush();
    /// Reopens a file that a checkpointed run was writing, truncated to the
    /// @p bytes written at the checkpoint, to append to it.
    void reopen(const std::string &path, const std::vector<std::string> &columns, std::size_t bytes);

    std::size_t n_columns() const { return columns.size(); }
    bool        is_open() const { return out.is_open(); }

  private:
    std::string              path;
    std::vector<std::string> columns;
    std::ofstream            out;
  };
} // namespace myocem::io

#endif
