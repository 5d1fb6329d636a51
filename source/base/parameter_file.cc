#include <myocem/base/input_error.h>
#include <myocem/base/parameter_file.h>

#include <deal.II/base/parameter_handler.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

namespace myocem
{
  namespace
  {
    std::string trim(const std::string &s)
    {
      const auto b = s.find_first_not_of(" \t\r");
      if (b == std::string::npos)
        return "";
      const auto e = s.find_last_not_of(" \t\r");
      return s.substr(b, e - b + 1);
    }

    // Collapses runs of blanks, as ParameterHandler does with names.
    std::string normalize(const std::string &s)
    {
      std::string out;
      bool        blank = false;
      for (char c : trim(s))
        {
          if (c == ' ' || c == '\t')
            {
              blank = true;
              continue;
            }
          if (blank && !out.empty())
            out += ' ';
          blank = false;
          out += c;
        }
      return out;
    }
  } // namespace

  std::string entry_path(const std::vector<std::string> &subsections, const std::string &entry)
  {
    std::string path;
    for (const auto &s : subsections)
      path += s + "/";
    return path + entry;
  }

  ParameterFile::ParameterFile(const std::string &filename)
    : file(filename)
  {
    std::ifstream in(filename);
    if (!in)
      throw InputError(filename + ": the parameter file cannot be opened");
    std::vector<std::string> subsections;
    std::string              line, logical;
    unsigned int             number = 0, start = 0;
    while (std::getline(in, line))
      {
        ++number;
        if (logical.empty())
          start = number;
        const auto hash = line.find('#');
        if (hash != std::string::npos)
          line.erase(hash);
        line = trim(line);
        if (!line.empty() && line.back() == '\\')
          {
            logical += line.substr(0, line.size() - 1) + " ";
            continue;
          }
        logical += line;
        const std::string text = normalize(logical);
        logical.clear();
        if (text.rfind("subsection ", 0) == 0)
          subsections.push_back(normalize(text.substr(11)));
        else if (text == "end" && !subsections.empty())
          subsections.pop_back();
        else if (text.rfind("set ", 0) == 0)
          {
            const auto eq = text.find('=');
            if (eq == std::string::npos)
              continue; // ParameterHandler reports the malformed line
            const std::string path = entry_path(subsections, normalize(text.substr(4, eq - 4)));
            lines[path]            = start;
            values[path]           = trim(text.substr(eq + 1));
          }
      }
  }

  std::string ParameterFile::directory() const
  {
    const auto parent = std::filesystem::path(file).parent_path();
    return parent.empty() ? std::string(".") : parent.string();
  }

  unsigned int ParameterFile::line_of(const std::string &path) const
  {
    const auto it = lines.find(path);
    return it == lines.end() ? 0 : it->second;
  }

  std::string ParameterFile::where(const std::string &path) const
  {
    const unsigned int line = line_of(path);
    return file + (line > 0 ? ":" + std::to_string(line) : std::string()) + ": ";
  }

  std::string ParameterFile::top_level_value(const std::string &entry,
                                             const std::string &fallback) const
  {
    const auto it = values.find(entry);
    return it == values.end() ? fallback : it->second;
  }

  void ParameterFile::parse_into(dealii::ParameterHandler &prm) const
  {
    try
      {
        prm.parse_input(file, "", /*skip_undefined=*/false, /*assert_mandatory_entries_are_found=*/true);
      }
    catch (const dealii::ExceptionBase &e)
      {
        std::ostringstream info;
        e.print_info(info);
        std::string message = info.str();
        for (auto &c : message)
          if (c == '\n')
            c = ' ';
        message = normalize(message);
        // deal.II writes "Line <5> of file <a.prm>: ..."; say it the usual way.
        static const std::regex located(R"(^Line <([0-9]+)> of file <[^>]*>?:\s*(.*)$)");
        std::smatch             match;
        if (std::regex_match(message, match, located))
          message = file + ":" + match[1].str() + ": " + match[2].str();
        else
          message = file + ": " + message;
        throw InputError(message);
      }
  }

  std::string ParameterFile::resolve_path(const std::string &name) const
  {
    if (name.empty())
      return name;
    const std::filesystem::path p(name);
    if (p.is_absolute())
      return name;
    return (std::filesystem::path(directory()) / p).lexically_normal().string();
  }

  void ParameterFile::check(const bool ok, const std::string &path, const std::string &what) const
  {
    if (!ok)
      throw InputError(where(path) + "entry '" + path + "': " + what);
  }

  void ParameterFile::require_readable(const std::string &path, const std::string &resolved) const
  {
    std::ifstream in(resolved);
    if (!in)
      throw InputError(where(path) + "entry '" + path + "': the file '" + resolved +
                       "' does not exist or cannot be read");
  }
} // namespace myocem
