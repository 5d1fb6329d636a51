#ifndef MYOCEM_BASE_INPUT_ERROR_H
#define MYOCEM_BASE_INPUT_ERROR_H

#include <stdexcept>
#include <string>

namespace myocem
{
  /// An error in the user's input (a .prm file, a CellML file, a mesh or a
  /// data file). The message names the file, the line or element and the
  /// problem; main() prints it and exits with status 2 before any output is
  /// written.
  class InputError : public std::runtime_error
  {
  public:
    explicit InputError(const std::string &message)
      : std::runtime_error(message)
    {}
  };

  /// A failure while a study runs (a figure that could not be measured, a
  /// solver that did not converge). main() prints it and exits with status 3.
  class RunError : public std::runtime_error
  {
  public:
    explicit RunError(const std::string &message)
      : std::runtime_error(message)
    {}
  };

  /// A numerical failure of one step (Newton did not converge, a field
  /// became NaN or Inf): the step may be retried with a smaller one. The
  /// message names the time, the field and the location. Thrown on all
  /// ranks together.
  class NumericalFailure : public RunError
  {
  public:
    explicit NumericalFailure(const std::string &message)
      : RunError(message)
    {}
  };

  /// A run stopped on request (SIGTERM, SIGINT) after writing a checkpoint;
  /// main() exits with status 4. Thrown on all ranks together.
  class Interrupted : public RunError
  {
  public:
    explicit Interrupted(const std::string &message)
      : RunError(message)
    {}
  };
} // namespace myocem

#endif
