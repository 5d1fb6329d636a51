#ifndef MYOCEM_STUDIES_STUDY_H
#define MYOCEM_STUDIES_STUDY_H

#include <myocem/base/output_directory.h>
#include <myocem/io/summary_writer.h>

#include <mpi.h>

#include <functional>
#include <iosfwd>
#include <memory>
#include <string>
#include <vector>

namespace dealii
{
  class ParameterHandler;
}

namespace myocem
{
  class ParameterFile;

  /// What a study gets from the application when it runs.
  struct RunContext
  {
    MPI_Comm              comm;
    const OutputDirectory *output;
    const ParameterFile   *parameter_file;
    /// Progress and log stream on rank 0, nullptr on the others.
    std::ostream *log;
    /// The summary that the application writes after run() (on rank 0).
    io::SummaryWriter *summary;
    /// --restart: the study goes on from the checkpoint in the output directory.
    bool restart = false;

    bool is_root() const { return log != nullptr; }
  };

  /**
   * A study: one numerical experiment that a .prm file selects with
   * `set Study type = NAME`. Each study class provides, ASPECT-style,
   *
   *   static void declare_parameters(dealii::ParameterHandler &prm);
   *   void parse_parameters(dealii::ParameterHandler &prm, const ParameterFile &file);
   *   void run(const RunContext &context);
   *
   * and registers itself with MYOCEM_REGISTER_STUDY in its source file.
   * parse_parameters() checks everything that can be checked before any
   * work is done and throws InputError; run() writes into the output
   * directory and fills the summary.
   */
  class Study
  {
  public:
    virtual ~Study() = default;
    virtual void parse_parameters(dealii::ParameterHandler &prm, const ParameterFile &file) = 0;
    virtual void run(const RunContext &context) = 0;
  };

  namespace studies
  {
    struct StudyInfo
    {
      std::string                                    name;
      std::string                                    description;
      std::function<void(dealii::ParameterHandler &)> declare_parameters;
      std::function<std::unique_ptr<Study>()>        create;
    };

    /// Adds a study to the registry; returns true (for static registration).
    bool register_study(const StudyInfo &info);

    /// The registered study called @p name; throws InputError if none is.
    const StudyInfo &find_study(const std::string &name);

    /// Names of all registered studies, sorted.
    std::vector<std::string> study_names();

    /// "a|b|c", the pattern of the `Study type` entry.
    std::string study_names_pattern();
  } // namespace studies
} // namespace myocem

/// Registers study class @p classname under @p name (a string literal).
#define MYOCEM_REGISTER_STUDY(classname, name, description)                             \
  namespace                                                                            \
  {                                                                                    \
    const bool myocem_study_registered_##classname = ::myocem::studies::register_study( \
      {name, description, &classname::declare_parameters,                              \
       []() -> std::unique_ptr<::myocem::Study> { return std::make_unique<classname>(); }}); \
  }

#endif
