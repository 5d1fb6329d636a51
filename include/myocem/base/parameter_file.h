#ifndef MYOCEM_BASE_PARAMETER_FILE_H
#define MYOCEM_BASE_PARAMETER_FILE_H

#include <cstddef>
#include <iosfwd>
#include <map>
#include <string>
#include <vector>

namespace dealii
{
  class ParameterHandler;
}

namespace myocem
{
  /**
   * A .prm file as text: where each entry is set (for messages that name the
   * line) and the few top-level entries that must be known before the full
   * set of parameters can be declared (the study type and the shared
   * libraries that may register more studies).
   *
   * Paths are the ParameterHandler's: "Subsection/Subsection/Entry name".
   */
  class ParameterFile
  {
  public:
    /// The longest value an entry may have, in characters (a list of about
    /// 10^4 numbers; no entry needs more, and deal.II's patterns take time
    /// quadratic in the length).
    static constexpr std::size_t max_value_length = 65536;

    /// Reads and scans @p filename; throws InputError if it cannot be read,
    /// if its subsections are unbalanced or a value is longer than
    /// max_value_length.
    explicit ParameterFile(const std::string &filename);

    const std::string &filename() const { return file; }

    /// Directory of the file, for resolving relative paths given in it.
    std::string directory() const;

    /// Line (1-based) where @p path is set, or 0 if it is not set in the file.
    unsigned int line_of(const std::string &path) const;

    /// "FILE:LINE: " for @p path, or "FILE: " if the file does not set it.
    std::string where(const std::string &path) const;

    /// Value of a top-level entry as written in the file, or @p fallback.
    std::string top_level_value(const std::string &entry, const std::string &fallback) const;

    /// Parses the file into @p prm. Subsections and entries that @p prm
    /// does not declare are refused first, by name and line, with the
    /// closest declared name suggested; deal.II's own exceptions (a value
    /// that does not match its pattern, a line it cannot read) become an
    /// InputError naming file, line and entry.
    void parse_into(dealii::ParameterHandler &prm) const;

    /// Resolves a file name given in the .prm: absolute paths stay, relative
    /// ones are taken relative to the directory of the .prm file.
    std::string resolve_path(const std::string &name) const;

    /// Throws an InputError "FILE:LINE: entry 'PATH': WHAT" unless @p ok: the
    /// cross-field checks of parse_parameters().
    void check(bool ok, const std::string &path, const std::string &what) const;

    /// The message for deal.II's refusal @p what of a value that matched
    /// its pattern (ParameterHandler::get_double and friends): file, line and
    /// entry of the value it names.
    std::string unreadable_value_message(const std::string &what) const;

    /// Checks that the file named by entry @p path (already resolved) exists
    /// and can be read; throws an InputError naming the entry otherwise.
    void require_readable(const std::string &path, const std::string &resolved) const;

    /// One statement of a .prm file, as ParameterHandler reads it.
    struct Statement
    {
      enum Kind
      {
        subsection, ///< `subsection NAME`
        end,        ///< `end`
        set,        ///< `set NAME = VALUE`
        other       ///< anything else (`include`, or what deal.II refuses)
      };
      Kind         kind = other;
      unsigned int line = 0;  ///< where the statement starts (continued lines joined)
      std::string  name;      ///< subsection or entry name, blanks collapsed
      std::string  value;     ///< of `set`
    };

    /// The statements of a .prm text; comments, blank lines and
    /// continuations (`\` at a line's end) resolved. Linear in the
    /// length of the text, whatever its lines are like.
    static std::vector<Statement> scan(std::istream &in);

  private:
    /// Refuses what @p prm does not declare, statement by statement.
    void check_declared(const dealii::ParameterHandler &prm) const;

    std::string                         file;
    std::vector<Statement>              statements;
    std::map<std::string, unsigned int> lines;
    std::map<std::string, std::string>  values;
  };

  /// Joins a subsection path and an entry name the way ParameterFile does.
  std::string entry_path(const std::vector<std::string> &subsections, const std::string &entry);
} // namespace myocem

#endif
