#include <myocem/base/output_directory.h>
#include <myocem/io/summary_writer.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace myocem::io
{
  std::string json_number(const double value)
  {
    if (!std::isfinite(value))
      return "null";
    // Shortest representation that reads back exactly.
    char buffer[32];
    for (int precision = 1; precision <= 17; ++precision)
      {
        std::snprintf(buffer, sizeof(buffer), "%.*g", precision, value);
        if (std::strtod(buffer, nullptr) == value)
          break;
      }
    return buffer;
  }

  namespace
  {
    std::string json_string(const std::string &s)
    {
      std::string out = "\"";
      for (char c : s)
        {
          if (c == '"' || c == '\\')
            out += '\\';
          if (c == '\n')
            {
              out += "\\n";
              continue;
            }
          out += c;
        }
      return out + "\"";
    }
  } // namespace

  void SummaryWriter::add(const std::string &key, const double value)
  {
    items.push_back({key, {value}, "", Item::number});
  }

  void SummaryWriter::add(const std::string &key, const std::vector<double> &values)
  {
    items.push_back({key, values, "", Item::array});
  }

  void SummaryWriter::add_text(const std::string &key, const std::string &value)
  {
    items.push_back({key, {}, value, Item::string});
  }

  std::vector<std::string> SummaryWriter::missing() const
  {
    std::vector<std::string> keys;
    for (const auto &item : items)
      for (double v : item.numbers)
        if (!std::isfinite(v))
          {
            keys.push_back(item.key);
            break;
          }
    return keys;
  }

  std::string SummaryWriter::to_json() const
  {
    std::string out = "{\n";
    for (std::size_t i = 0; i < items.size(); ++i)
      {
        const Item &item = items[i];
        out += "  " + json_string(item.key) + ": ";
        if (item.kind == Item::number)
          out += json_number(item.numbers[0]);
        else if (item.kind == Item::string)
          out += json_string(item.text);
        else
          {
            out += "[";
            for (std::size_t k = 0; k < item.numbers.size(); ++k)
              out += (k ? ", " : "") + json_number(item.numbers[k]);
            out += "]";
          }
        out += (i + 1 < items.size() ? ",\n" : "\n");
      }
    return out + "}\n";
  }

  void SummaryWriter::write(const std::string &path) const
  {
    write_file_atomically(path, to_json());
  }
} // namespace myocem::io
