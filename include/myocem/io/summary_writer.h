#ifndef MYOCEM_IO_SUMMARY_WRITER_H
#define MYOCEM_IO_SUMMARY_WRITER_H

#include <string>
#include <utility>
#include <vector>

namespace myocem::io
{
  /**
   * summary.json: the key figures of a study as named numbers, arrays of
   * numbers and strings, in the order they were added. A figure that the
   * study failed to measure (NaN or infinite) is written as null and counted
   * by missing(), which makes the run's exit status non-zero.
   */
  class SummaryWriter
  {
  public:
    void add(const std::string &key, double value);
    void add(const std::string &key, const std::vector<double> &values);
    void add_text(const std::string &key, const std::string &value);

    /// Keys whose value (or an element of it) is null.
    std::vector<std::string> missing() const;

    std::string to_json() const;

    /// Writes the file atomically.
    void write(const std::string &path) const;

  private:
    struct Item
    {
      std::string         key;
      std::vector<double> numbers;
      std::string         text;
      enum Kind
      {
        number,
        array,
        string
      } kind;
    };
    std::vector<Item> items;
  };

  /// A number as JSON: shortest text that reads back to the same double,
  /// "null" if it is not finite.
  std::string json_number(double value);
} // namespace myocem::io

#endif
