// The myocem executable: `myocem FILE.prm`, also under `mpirun -np N`.
#include <myocem/app/application.h>
#include <myocem/base/input_error.h>

#include <deal.II/base/mpi.h>

#include <exception>
#include <iostream>

int main(int argc, char **argv)
{
  dealii::Utilities::MPI::MPI_InitFinalize mpi(argc, argv, 1);
  const bool root = dealii::Utilities::MPI::this_mpi_process(MPI_COMM_WORLD) == 0;
  try
    {
      const std::vector<std::string> args(argv + 1, argv + argc);
      return myocem::run_application(myocem::parse_command_line(args), MPI_COMM_WORLD);
    }
  catch (const myocem::InputError &e)
    {
      if (root)
        std::cerr << "myocem: error: " << e.what() << std::endl;
      return 2;
    }
  catch (const myocem::Interrupted &e)
    {
      if (root)
        std::cerr << "myocem: " << e.what() << std::endl;
      return 4;
    }
  catch (const std::exception &e)
    {
      std::cerr << "myocem: error: " << e.what() << std::endl;
      if (dealii::Utilities::MPI::n_mpi_processes(MPI_COMM_WORLD) > 1)
        MPI_Abort(MPI_COMM_WORLD, 3);
      return 3;
    }
}
