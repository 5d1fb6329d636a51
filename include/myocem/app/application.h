// The program layer: the command line, and the run of the study that a
// .prm file selects. It is the one layer that knows the studies (base/ is
// below every other layer and includes none of them).
#ifndef MYOCEM_APP_APPLICATION_H
#define MYOCEM_APP_APPLICATION_H

#include <mpi.h>

#include <string>
#include <vector>

namespace myocem
{
  /// The command line of `myocem`, parsed.
  struct CommandLine
  {
    std::string parameter_file;
    std::string output_directory; ///< from -o/--output-directory, empty if not given
    bool        overwrite        = false;
    bool        restart          = false; ///< --restart: go on from the checkpoint in the output directory
    bool        print_parameters = false;
    std::string print_study; ///< study for --print-parameters, empty: the default
    bool        help         = false;
    bool        list_studies = false;
    bool        check_only   = false; ///< --check: validate the input, run nothing
  };

  /// Parses argv; throws InputError on unknown options.
  CommandLine parse_command_line(const std::vector<std::string> &arguments);

  /// Runs the application; returns the exit status (0: success, 2: input
  /// error, 3: the run failed or a figure could not be measured).
  int run_application(const CommandLine &command_line, MPI_Comm comm);

  /// Loads the shared libraries named by `Additional shared libraries`
  /// (plugins that register studies, materials or cell models).
  void load_shared_libraries(const std::vector<std::string> &libraries,
                             const std::string              &where);
} // namespace myocem

#endif
