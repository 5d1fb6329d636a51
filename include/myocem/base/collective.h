#ifndef MYOCEM_BASE_COLLECTIVE_H
#define MYOCEM_BASE_COLLECTIVE_H

#include <myocem/base/input_error.h>

#include <deal.II/base/mpi.h>

#include <string>

namespace myocem
{
  /// Runs @p action on rank 0 and carries an InputError from there to all
  /// ranks, so that no rank waits in a collective call for one that threw.
  /// Collective.
  template <typename F>
  void on_root_collectively(const MPI_Comm comm, F action)
  {
    std::string error;
    if (dealii::Utilities::MPI::this_mpi_process(comm) == 0)
      try
        {
          action();
        }
      catch (const InputError &e)
        {
          error = e.what();
        }
    error = dealii::Utilities::MPI::broadcast(comm, error, 0);
    if (!error.empty())
      throw InputError(error);
  }
} // namespace myocem

#endif
