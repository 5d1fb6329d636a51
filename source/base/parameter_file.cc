#include <myocem/base/input_error.h>
#include <myocem/base/parameter_file.h>

#include <deal.II/base/parameter_handler.h>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <cstdlib>
#include <cmath>
#include <cerrno>
#include <regex>
#include <set>
#include <sstream>

namespace myocem
{
  namespace
  {
    bool is_blank(const char c)
    {
      return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f' || c == '\n';
    }

    std::string trim(const std::string &s)
    {
      std::size_t b = 0, e = s.size();
      while (b < e && is_blank(s[b]))
        ++b;
      while (e > b && is_blank(s[e - 1]))
        --e;
      return s.substr(b, e - b);
    }

    // Collapses runs of blanks, as ParameterHandler does with names.
    std::string normalize(const std::string &s)
    {
      std::string out;
      bool        blank = false;
      for (char c : trim(s))
        {
          if (is_blank(c))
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

    // The keywords as ParameterHandler accepts them: lower or upper case.
    bool starts_with_keyword(const std::string &text, const char *lower, const char *upper)
    {
      return text.rfind(lower, 0) == 0 || text.rfind(upper, 0) == 0;
    }

    // Edit distance, ignoring case; names longer than any declared one are
    // not compared (no suggestion is near them, and the cost stays small).
    std::size_t edit_distance(const std::string &a, const std::string &b)
    {
      std::vector<std::size_t> row(b.size() + 1);
      for (std::size_t j = 0; j <= b.size(); ++j)
        row[j] = j;
      for (std::size_t i = 1; i <= a.size(); ++i)
        {
          std::size_t diagonal = row[0];
          row[0]               = i;
          for (std::size_t j = 1; j <= b.size(); ++j)
            {
              const std::size_t above = row[j];
              const bool        same  = std::tolower(static_cast<unsigned char>(a[i - 1])) ==
                                  std::tolower(static_cast<unsigned char>(b[j - 1]));
              row[j]   = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (same ? 0 : 1)});
              diagonal = above;
            }
        }
      return row[b.size()];
    }

    // The declared name nearest to @p name, if it is near enough to be a
    // likely misspelling: at most a third of the letters of the longer of
    // the two (at least 2) off.
    std::string closest_name(const std::string &name, const std::set<std::string> &candidates)
    {
      std::string best;
      std::size_t best_distance = std::string::npos;
      if (name.size() > 200)
        return best;
      for (const auto &c : candidates)
        {
          const std::size_t d = edit_distance(name, c);
          if (d <= std::max<std::size_t>(2, std::max(name.size(), c.size()) / 3) && d < best_distance)
            {
              best          = c;
              best_distance = d;
            }
        }
      return best;
    }

    std::string quoted_list(const std::set<std::string> &names, const std::size_t at_most)
    {
      std::string out;
      std::size_t n = 0;
      for (const auto &name : names)
        {
          if (n == at_most)
            {
              out += ", and " + std::to_string(names.size() - at_most) + " more";
              break;
            }
          out += (n++ ? ", '" : "'") + name + "'";
        }
      return out;
    }

    // The declared structure of a ParameterHandler: for each subsection
    // path ("" at the top, "A/B" inside), its subsections and entries.
    struct Declared
    {
      std::set<std::string> subsections, entries;
    };

    std::map<std::string, Declared> declared_structure(const dealii::ParameterHandler &prm)
    {
      std::stringstream printed;
      prm.print_parameters(printed, dealii::ParameterHandler::ShortPRM);
      std::map<std::string, Declared> tree;
      std::vector<std::string>        path;
      tree[""];
      for (const auto &s : ParameterFile::scan(printed))
        {
          const std::string here = entry_path(path, "");
          if (s.kind == ParameterFile::Statement::subsection)
            {
              tree[here].subsections.insert(s.name);
              path.push_back(s.name);
              tree[entry_path(path, "")];
            }
          else if (s.kind == ParameterFile::Statement::end && !path.empty())
            path.pop_back();
          else if (s.kind == ParameterFile::Statement::set)
            tree[here].entries.insert(s.name);
        }
      return tree;
    }

    std::string describe(const std::vector<std::string> &path)
    {
      if (path.empty())
        return "the top level";
      std::string p = entry_path(path, "");
      p.pop_back(); // the trailing '/'
      return "subsection '" + p + "'";
    }

    // deal.II writes "Line <5> of file <a.prm>: ..." (one message lacks the
    // '>'); say it the usual way, "a.prm:5: ...". Plain string operations:
    // a message may hold a whole line of the input, of any length.
    std::string located_message(const std::string &message, const std::string &file)
    {
      const std::string head = "Line <", middle = "> of file <";
      std::size_t       digits = head.size();
      if (message.compare(0, head.size(), head) != 0)
        return file + ": " + message;
      while (digits < message.size() && std::isdigit(static_cast<unsigned char>(message[digits])))
        ++digits;
      if (digits == head.size() || message.compare(digits, middle.size(), middle) != 0)
        return file + ": " + message;
      const std::string line = message.substr(head.size(), digits - head.size());
      const std::size_t name = digits + middle.size();
      const std::size_t closed = message.find(">:", name), colon = message.find(':', name);
      if (closed != std::string::npos && (colon == std::string::npos || closed < colon))
        return message.substr(name, closed - name) + ":" + line + ": " + trim(message.substr(closed + 2));
      if (colon != std::string::npos)
        return message.substr(name, colon - name) + ":" + line + ": " + trim(message.substr(colon + 1));
      return file + ": " + message;
    }
  } // namespace

  std::string entry_path(const std::vector<std::string> &subsections, const std::string &entry)
  {
    std::string path;
    for (const auto &s : subsections)
      path += s + "/";
    return path + entry;
  }

  std::vector<ParameterFile::Statement> ParameterFile::scan(std::istream &in)
  {
    std::vector<Statement> out;
    std::string            line, logical;
    unsigned int           number = 0, start = 0;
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
            line.pop_back();
            logical += line + " ";
            continue;
          }
        logical += line;
        const std::string text = normalize(logical);
        logical.clear();
        if (text.empty())
          continue;
        Statement s;
        s.line = start;
        if (starts_with_keyword(text, "subsection ", "SUBSECTION "))
          {
            s.kind = Statement::subsection;
            s.name = normalize(text.substr(11));
          }
        else if (text == "end" || text == "END")
          s.kind = Statement::end;
        else if (starts_with_keyword(text, "set ", "SET ") && text.find('=') != std::string::npos)
          {
            const auto eq = text.find('=');
            s.kind        = Statement::set;
            s.name        = normalize(text.substr(4, eq - 4));
            s.value       = trim(text.substr(eq + 1));
          }
        out.push_back(std::move(s));
      }
    return out;
  }

  ParameterFile::ParameterFile(const std::string &filename)
    : file(filename)
  {
    std::ifstream in(filename, std::ios::binary);
    if (!in)
      throw InputError(filename + ": the parameter file cannot be opened");
    statements = scan(in);
    // The nesting is checked here, before anything reads the values: an
    // unbalanced file is refused with the line that opened what is left open.
    std::vector<std::pair<std::string, unsigned int>> open; // name, line
    std::vector<std::string>                          subsections;
    for (const auto &s : statements)
      switch (s.kind)
        {
          case Statement::subsection:
            open.emplace_back(s.name, s.line);
            subsections.push_back(s.name);
            break;
          case Statement::end:
            if (open.empty())
              throw InputError(file + ":" + std::to_string(s.line) +
                               ": 'end' without a subsection to close");
            open.pop_back();
            subsections.pop_back();
            break;
          case Statement::set:
            {
              const std::string path = entry_path(subsections, s.name);
              // deal.II's list patterns split a value in time quadratic in its
              // length (10^6 characters: minutes): no entry needs that much.
              if (s.value.size() > max_value_length)
                throw InputError(file + ":" + std::to_string(s.line) + ": the value of entry '" +
                                 path.substr(0, 200) + (path.size() > 200 ? "..." : "") + "' has " +
                                 std::to_string(s.value.size()) + " characters; at most " +
                                 std::to_string(max_value_length) + " are read");
              // deal.II reads {a|b} as the variants of a parameter loop
              // and then checks no pattern: a value with a brace would
              // reach a study unchecked.
              if (s.value.find('{') != std::string::npos)
                throw InputError(file + ":" + std::to_string(s.line) + ": the value of entry '" +
                                 path.substr(0, 200) + (path.size() > 200 ? "..." : "") +
                                 "' contains '{': myocem reads one value per entry (no {a|b} variants)");
              lines[path]            = s.line;
              values[path]           = s.value;
              break;
            }
          case Statement::other:
            break;
        }
    if (!open.empty())
      throw InputError(file + ":" + std::to_string(open.back().second) + ": subsection '" + open.back().first +
                       "' opened on line " + std::to_string(open.back().second) +
                       " is never closed (no 'end' for it before the end of the file)");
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

  void ParameterFile::check_declared(const dealii::ParameterHandler &prm) const
  {
    const auto               tree = declared_structure(prm);
    std::vector<std::string> path;
    // An `include` brings another file's statements into the current
    // subsection: deal.II checks those.
    for (const auto &s : statements)
      {
        if (s.kind == Statement::end)
          {
            path.pop_back(); // balanced: the constructor checked it
            continue;
          }
        if (s.kind == Statement::other)
          continue;
        const auto here = tree.find(entry_path(path, ""));
        if (here == tree.end())
          continue;
        const Declared &d      = here->second;
        const auto      prefix = file + ":" + std::to_string(s.line) + ": ";
        if (s.kind == Statement::subsection)
          {
            if (d.subsections.count(s.name) == 0)
              {
                const auto  guess = closest_name(s.name, d.subsections);
                std::string message =
                  prefix + "no subsection '" + s.name + "' in " + describe(path) + "; ";
                if (!guess.empty())
                  message += "did you mean '" + guess + "'? ";
                message += d.subsections.empty() ? std::string("there are no subsections here")
                                                 : "the subsections here are: " + quoted_list(d.subsections, 100);
                throw InputError(message);
              }
            path.push_back(s.name);
          }
        else if (d.entries.count(s.name) == 0)
          {
            const auto  guess   = closest_name(s.name, d.entries);
            std::string message = prefix + "no entry '" + s.name + "' in " + describe(path) + "; ";
            if (!guess.empty())
              message += "did you mean '" + guess + "'? ";
            message += d.entries.empty() ? std::string("there are no entries here")
                                         : "the entries here are: " + quoted_list(d.entries, 12);
            message += " (`myocem --print-parameters " + top_level_value("Study type", "single cell") +
                       "` documents them)";
            throw InputError(message);
          }
      }
  }

  void ParameterFile::parse_into(dealii::ParameterHandler &prm) const
  {
    check_declared(prm);
    // deal.II's Double pattern accepts numbers that std::strtod cannot hold
    // (1e-400 underflows); ParameterHandler::get_double then fails deep in
    // a study. Every number written in a value must be a finite double.
    for (const auto &[path, value] : values)
      {
        static const std::regex number(R"([+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?)");
        std::string             token;
        std::istringstream      words(value);
        while (std::getline(words, token, ','))
          {
            std::istringstream parts(token);
            std::string        word;
            while (parts >> word)
              if (std::regex_match(word, number))
                {
                  errno             = 0;
                  const double x    = std::strtod(word.c_str(), nullptr);
                  const bool   fits = errno != ERANGE && std::isfinite(x);
                  if (!fits)
                    throw InputError(where(path) + "entry '" + path + "': the number " + word +
                                     " is not representable as a double (it over- or underflows)");
                }
          }
      }
    try
      {
        prm.parse_input(file, "", /*skip_undefined=*/false, /*assert_mandatory_entries_are_found=*/true);
      }
    catch (const dealii::ExceptionBase &e)
      {
        std::ostringstream info;
        e.print_info(info);
        std::string message = info.str();
        std::replace(message.begin(), message.end(), '\n', ' ');
        throw InputError(located_message(normalize(message), file));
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

  std::string ParameterFile::unreadable_value_message(const std::string &what) const
  {
    // deal.II names the entry as "for entry <NAME>", without its subsection.
    static const std::regex entry(R"(for\s+entry\s+<([^>]*)>)");
    std::smatch             m;
    if (std::regex_search(what, m, entry))
      for (const auto &[path, value] : values)
        if (path == m[1].str() || (path.size() > m[1].length() &&
                                   path.compare(path.size() - m[1].length() - 1, std::string::npos,
                                                "/" + m[1].str()) == 0))
          return where(path) + "entry '" + path + "': the value '" + value.substr(0, 80) +
                 (value.size() > 80 ? "..." : "") + "' cannot be read as the number it must be";
    return file + ": a value cannot be read as the number it must be";
  }

  void ParameterFile::require_readable(const std::string &path, const std::string &resolved) const
  {
    std::ifstream in(resolved);
    if (!in)
      throw InputError(where(path) + "entry '" + path + "': the file '" + resolved +
                       "' does not exist or cannot be read");
  }
} // namespace myocem
